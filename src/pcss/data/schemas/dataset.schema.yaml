$schema: "https://json-schema.org/draft/2020-12/schema"
$id: "https://pcss.invalid/schemas/dataset.schema.yaml"
title: pcss dataset registry entry (pcss/data/datasets/<name>.yaml, or <name>.yaml in a folder of dataset_dirs)
description: >-
  One file per dataset: where its raw files are, how to read them, units and offset, tiling,
  the dataset's own class ids, the experiments' class maps and the splits. Every level whose
  keys are fixed forbids other keys, so a misspelt key is an error that names the key.
  Label ids are written as YAML integers (`6: building`); digit strings are accepted too, in
  case a loader round-trips the file through JSON. Cross-field rules that JSON Schema cannot
  express (name == file stem, default_class_map names a class map, map keys are ids listed in
  `classes`, map values index `names`, ignore is not a map value) are checked by the loader
  and by tests/test_dataset_registry.py.
type: object
additionalProperties: false
required: [name, description, kind, sensor, source, location, format, read, unit, to_metres,
           offset, crs, tiling, classes, class_maps, default_class_map, splits, unknowns]
properties:
  name:
    description: the file stem
    $ref: "#/$defs/identifier"
  description: {type: string, minLength: 1}
  kind:
    description: "als: airborne; mls: mobile (accumulated clouds); scans: spinning-LiDAR frames"
    enum: [als, mls, scans]
  sensor:
    description: sensor in words, or "unknown"
    type: string
    minLength: 1
  source: {$ref: "#/$defs/source"}
  location:
    description: >-
      root of the raw files; ${VAR} and ${VAR:-default} are expanded by the loader; a relative
      path is relative to the working directory of the workflow (the repository root)
    type: string
    minLength: 1
  format:
    description: >-
      pcss.io format name (pcss.io.FORMATS). "unknown" marks a dataset whose raw format has no
      pcss.io reader or is not known (it must be converted before use; the loader refuses it).
    enum: [las, ply, kitti, oakland, vaihingen, text, parquet, unknown]
  read: {$ref: "#/$defs/read"}
  unit:
    description: native coordinate unit
    enum: [m, us_survey_foot, foot, unknown]
  to_metres:
    description: multiply native coordinates by this (after subtracting offset)
    type: number
    exclusiveMinimum: 0
  offset:
    description: native units, subtracted from x, y, z first
    type: array
    items: {type: number}
    minItems: 3
    maxItems: 3
  crs:
    description: coordinate reference system in words, or "unknown"
    type: string
    minLength: 1
  tiling: {$ref: "#/$defs/tiling"}
  projection: {$ref: "#/$defs/projection"}
  classes:
    description: >-
      the dataset's own label ids (the `label` column) -> names. May be empty only where the
      ids are not known (then listed under unknowns).
    type: object
    propertyNames: {$ref: "#/$defs/label_id"}
    additionalProperties: {type: string, minLength: 1}
  class_maps:
    description: experiment class maps, by name
    type: object
    minProperties: 1
    propertyNames: {$ref: "#/$defs/identifier"}
    additionalProperties: {$ref: "#/$defs/class_map"}
  default_class_map:
    description: a key of class_maps
    $ref: "#/$defs/identifier"
  splits:
    description: >-
      split name -> list of parts. May be empty only where no split is known (then listed
      under unknowns).
    type: object
    propertyNames: {$ref: "#/$defs/identifier"}
    additionalProperties:
      type: array
      minItems: 1
      items: {$ref: "#/$defs/part"}
  unknowns:
    description: facts that are not known (each one a short sentence)
    type: array
    items: {type: string, minLength: 1}
  sample:
    description: >-
      A small real sample that the demo and the tests use when its files are present (at
      `location`), and that `snakemake samples` fetches from its public source: each file
      pinned to a commit and verified by its sha256.
    type: object
    additionalProperties: false
    required: [licence, files]
    properties:
      licence:
        description: the sample's licence, and whether it may be redistributed
        type: string
        minLength: 1
      files:
        type: array
        minItems: 1
        items:
          type: object
          additionalProperties: false
          required: [path, url, sha256]
          properties:
            path: {type: string, minLength: 1, description: "relative to location"}
            url: {type: string, pattern: "^https?://\\S+$"}
            sha256: {type: string, pattern: "^[0-9a-f]{64}$"}

# A sensor's field of view belongs to spinning-LiDAR frames only.
if: {required: [projection]}
then:
  properties:
    kind: {const: scans}

$defs:
  projection:
    description: >-
      kind scans only: the vertical field of view (degrees) of the spherical range-image
      projection (pcss.range.projection, thesis eqs. 3.1-3.2 in the RangeNet++ convention):
      image row 0 looks at fov_up, the last row at fov_down; points outside are clipped into
      the first or last row. The loader checks fov_down < fov_up. Say in the source notes
      where the numbers come from (a reference config, or measured elevations).
    type: object
    additionalProperties: false
    required: [fov_up, fov_down]
    properties:
      fov_up: {type: number, minimum: -90, maximum: 90}
      fov_down: {type: number, minimum: -90, maximum: 90}

  identifier:
    type: string
    pattern: "^[a-z][a-z0-9_]*$"

  label_id:
    anyOf:
      - {type: integer}
      - {type: string, pattern: "^-?[0-9]+$"}

  url_or_unknown:
    anyOf:
      - {type: string, pattern: "^(https?|ftp)://\\S+$"}
      - {const: unknown}

  source:
    description: >-
      acquisition facts and what the download rules (workflow/rules/download.smk) fetch: each
      archive is downloaded to <datasets_root>/<name>/downloads/<archive name>, verified and
      extracted into `location`. An archive whose url is unknown, or any archive of a dataset
      that needs registration, is not downloaded (unless a mirror is configured): the job
      stops with `instructions`, saying what to fetch, from where and where to put it.
    type: object
    additionalProperties: false
    required: [page, urls, registration, licence, citation]
    properties:
      page: {$ref: "#/$defs/url_or_unknown"}
      urls:
        description: download addresses or share pages as the sources give them; may be empty
        type: array
        items: {type: string, pattern: "^(https?|ftp)://\\S+$"}
      archives:
        description: the files the dataset is distributed as (absent or empty - nothing to fetch)
        type: array
        items: {$ref: "#/$defs/archive"}
      instructions:
        description: >-
          how a person gets the files where the workflow cannot (registration, no known
          address, a password): shown by the download job, with the archive and target path
        type: string
        minLength: 1
      registration:
        description: whether an account or request form is needed
        anyOf:
          - {type: boolean}
          - {const: unknown}
      licence: {type: string, minLength: 1}
      citation: {type: string, minLength: 1}
      notes:
        description: disagreements between sources and quirks that matter
        type: string

  archive:
    type: object
    additionalProperties: false
    required: [name, url, sha256, size]
    properties:
      name:
        description: >-
          file name in downloads/ and on a mirror (<mirror>/<dataset>/<name>); its suffix picks
          the extraction (.zip, .tar[.gz|.bz2|.xz], .tgz, .gz, .7z; anything else is copied as is)
        type: string
        pattern: "^[A-Za-z0-9][A-Za-z0-9._+-]*$"
      url: {$ref: "#/$defs/url_or_unknown"}
      sha256:
        description: published checksum, or unknown (then the first download records one in checksums.lock)
        anyOf:
          - {type: string, pattern: "^[0-9a-fA-F]{64}$"}
          - {const: unknown}
      size:
        description: exact size in bytes where published, else unknown
        anyOf:
          - {type: integer, minimum: 1}
          - {const: unknown}
      extract_to:
        description: folder under location that receives the members (default location itself)
        type: string
        pattern: "^[A-Za-z0-9_.-]+(/[A-Za-z0-9_.-]+)*$"
      anchors:
        description: >-
          glob patterns of path components; each member's path is cut to start at the first
          component that matches one (so an unknown top folder in the archive does not matter);
          members with no match keep their path
        type: array
        items: {type: string, minLength: 1}
      note:
        description: where the entry rests on an assumption (a name of our choosing, an assumed extension)
        type: string

  read:
    description: options for pcss.io.read, by format
    type: object
    additionalProperties: false
    properties:
      fields:
        description: "ply: canonical column name -> PLY property name"
        type: object
        minProperties: 1
        propertyNames: {$ref: "#/$defs/identifier"}
        additionalProperties: {type: string, minLength: 1}
      columns:
        description: "text: canonical column name of each whitespace-separated column, in order"
        type: array
        minItems: 3
        items: {$ref: "#/$defs/identifier"}
      delimiter:
        description: "text: column separator (default: any run of whitespace)"
        type: string
        minLength: 1
      skip_rows:
        description: "text: header lines skipped before the data"
        type: integer
        minimum: 0
      grid:
        description: "kitti: the frame is stored as a fixed rings x columns grid"
        type: object
        additionalProperties: false
        required: [rings, columns, order]
        properties:
          rings: {type: integer, minimum: 1}
          columns: {type: integer, minimum: 1}
          order:
            description: "storage order of the grid cells: column_major = ring index cycles fastest (RELLIS-3D Ouster)"
            enum: [column_major, row_major]

  tiling:
    oneOf:
      - type: object
        description: >-
          square tiles of `size` metres (coordinates after offset and to_metres), each read
          with a `buffer` (metres) of context points around it
        additionalProperties: false
        required: [mode, size, buffer]
        properties:
          mode: {const: grid}
          size: {type: number, exclusiveMinimum: 0}
          buffer: {type: number, minimum: 0}
      - type: object
        description: each frame (scan file) is one tile
        additionalProperties: false
        required: [mode]
        properties:
          mode: {const: frames}

  class_map:
    description: >-
      native id -> experiment class index (position in `names`); any id not listed gets
      `ignore` (the point is kept, never dropped)
    type: object
    additionalProperties: false
    required: [names, ignore, map]
    properties:
      description: {type: string}
      names:
        type: array
        minItems: 1
        uniqueItems: true
        items: {$ref: "#/$defs/identifier"}
      ignore: {type: integer}
      map:
        description: may be empty only where the native ids are not known
        type: object
        propertyNames: {$ref: "#/$defs/label_id"}
        additionalProperties: {type: integer, minimum: 0}

  part:
    description: >-
      one piece of a split: files (glob patterns relative to location) and/or a list_file
      (relative to location; one entry per line, the first whitespace-separated field is a
      point file relative to the list file's folder, later fields such as a label file are
      format-specific), optionally cut to a region (native units, half-open [min, max)).
    type: object
    additionalProperties: false
    anyOf:
      - required: [files]
      - required: [list_file]
    properties:
      files:
        type: array
        minItems: 1
        items: {type: string, minLength: 1}
      list_file: {type: string, minLength: 1}
      region:
        type: object
        additionalProperties: false
        minProperties: 1
        properties:
          xmin: {type: number}
          xmax: {type: number}
          ymin: {type: number}
          ymax: {type: number}
      note:
        description: where a part rests on an assumption, say so here
        type: string

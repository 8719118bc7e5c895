"""Deterministic synthetic scenes (the embedded demo), written in the raw formats of real data.

Three generators, each ``generate_*(cfg, seed, out_dir) -> list[Path]``:

- ``generate_als``: an airborne urban block as LAS 1.4 point format 6 (like DublinCity);
- ``generate_mls``: a mobile-mapping street corridor as Toronto-3D style binary PLY;
- ``generate_frames``: spinning 64-beam LiDAR frames as SemanticKITTI ``.bin``/``.label``.

Scenes are labelled triangle meshes ray cast with open3d; every random choice comes from a
numpy Generator seeded by ``seed`` (no global state, no clock), so a seed gives byte-identical
files.
"""

from pcss.datasets.synthetic.als import ALS_CLASSES, AlsConfig, build_als_scene, generate_als
from pcss.datasets.synthetic.frames import FramesConfig, generate_frames
from pcss.datasets.synthetic.mls import MLS_CLASSES, MlsConfig, StreetScene, build_street_scene, generate_mls

__all__ = ["ALS_CLASSES", "AlsConfig", "build_als_scene", "generate_als",
           "MLS_CLASSES", "MlsConfig", "StreetScene", "build_street_scene", "generate_mls",
           "FramesConfig", "generate_frames"]

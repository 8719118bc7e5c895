"""pcss.schema.parse_json: JSON that pcss wrote is parsed as untrusted input (issue 24)."""

import pytest

from pcss.errors import CloudFormatError, ConfigError
from pcss.schema import JSON_MAX_DEPTH, json_depth, parse_json


def test_a_document_within_the_bounds_parses():
    assert parse_json('{"a": [1, {"b": "[[[{"}]}', "x.json") == {"a": [1, {"b": "[[[{"}]}


@pytest.mark.parametrize("text, depth", [("1", 0), ("[]", 1), ('{"a": [[]]}', 3), ('["]]]", ["\\"["]]', 2)])
def test_depth_skips_brackets_inside_strings(text, depth):
    assert json_depth(text.encode()) == depth


def test_deep_nesting_is_refused_before_parsing_naming_the_file():
    with pytest.raises(ConfigError, match=r"f\.json: JSON nested 30000 levels"):
        parse_json("[" * 30000 + "]" * 30000, "f.json")
    assert parse_json("[" * JSON_MAX_DEPTH + "]" * JSON_MAX_DEPTH, "f.json") is not None


def test_oversized_and_invalid_documents_name_the_file_with_the_callers_error():
    with pytest.raises(CloudFormatError, match="c.ply: .* more than the 10 allowed"):
        parse_json('"' + "x" * 20 + '"', "ignored", error=lambda m: CloudFormatError("c.ply", m), max_bytes=10)
    with pytest.raises(ConfigError, match="s.json: not valid JSON"):
        parse_json("{bad", "s.json")
    with pytest.raises(ConfigError, match="s.json: not valid JSON"):
        parse_json(b"\xff\xfe", "s.json")

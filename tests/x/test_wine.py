"""Wine's d3dxof test vectors (../shared/corpus/x/wine/, see its MANIFEST): what loads, what is rejected."""

import numpy as np
import pytest

from kinema.errors import XFileError
from kinema.io import x
from tests.conftest import shared_path

BUFFER_OK = [
    "object_syntax_semicolon_txt", "object_syntax_semicolon_bin", "object_syntax_comma_txt", "object_syntax_comma_bin",
    "object_syntax_multi_semicolons_txt", "object_syntax_multi_semicolons_bin",
    "object_syntax_multi_semicolons_and_comma_txt", "object_syntax_multi_semicolons_and_comma_bin",
    "object_syntax_full_integer_list_bin", "object_syntax_mixed_integer_list_bin",
]
BUFFER_BAD = [
    "object_syntax_multi_commas_txt", "object_syntax_multi_commas_bin", "object_syntax_comma_and_semicolon_txt",
    "object_syntax_comma_and_semicolon_bin", "object_syntax_no_ending_separator_txt", "object_syntax_no_ending_separator_bin",
    "object_syntax_array_no_separator_txt", "object_syntax_array_no_separator_bin",
    "object_syntax_integer_list_semicolon_bin", "object_syntax_integer_list_comma_bin",
]


def wine(name):
    return shared_path("corpus", "x", "wine", name if name.endswith(".x") else name + ".x")


def registry(*template_files):
    reg = x.TemplateRegistry()
    for f in template_files:
        reg.register(wine(f).read_bytes())
    return reg


@pytest.mark.parametrize("name", BUFFER_OK)
def test_buffer_objects_load(name):
    xf = x.read(wine(name), templates=registry("template_syntax_array_mixed"))
    (o,) = xf.objects
    assert o.template_name == "Buffer" and o["num_elem"] == 3
    assert list(o["value"]) == [0, 1, 2] and o["dummy"] == 5
    assert xf.float_size == 64


@pytest.mark.parametrize("name", BUFFER_BAD)
def test_buffer_objects_rejected(name):
    with pytest.raises(XFileError, match="separator"):
        x.read(wine(name), templates=registry("template_syntax_array_mixed"))


def test_empty_array():
    (o,) = x.read(wine("object_syntax_empty_array"), templates=registry("template_syntax_array_mixed")).objects
    assert o["num_elem"] == 0 and len(o["value"]) == 0 and o["dummy"] == 1234


@pytest.mark.parametrize("name, text", [("object_syntax_string_normal", "foobar"), ("object_syntax_string_with_separator", "foo;bar"), ("object_syntax_string_bin", "foobar")])
def test_strings(name, text):
    (o,) = x.read(wine(name), templates=registry("template_syntax_string")).objects
    assert o["filename"] == text


@pytest.mark.parametrize("name, objname", [("object", "Object"), ("compressed_object", "Object"), ("object_noname", None)])
def test_header_objects(name, objname):
    xf = x.read(wine(name), templates=registry("template"))
    (o,) = xf.objects
    assert o.name == objname and o.values == {"major": 1, "minor": 2, "flags": 3}
    assert xf.format == ("tzip" if name.startswith("compressed") else "txt")


def test_templates_register():
    for f in ("template", "compressed_template"):
        reg = x.TemplateRegistry()
        (t,) = reg.register(wine(f).read_bytes())
        assert t.name == "Header" and [m.type for m in t.members] == ["WORD", "WORD", "DWORD"]
    reg = x.TemplateRegistry.standard()
    (t,) = reg.register(wine("template_using_index_color_lower").read_bytes())
    assert t.members[1].type == "indexColor"  # Wine's alias of IndexedColor
    with pytest.raises(XFileError, match="IndexColor"):
        x.TemplateRegistry.standard().register(wine("template_using_index_color_upper").read_bytes())


def test_complex_object():
    (o,) = x.read(wine("object_complex"), templates=registry("templates_complex_object")).objects
    assert o["nVertices"] == 4 and o["nFaces"] == 3
    np.testing.assert_array_equal(o["vertices"].numeric(), [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])
    assert [list(f["faceVertexIndices"]) for f in o["faces"]] == [[0, 1, 2], [1, 2, 3], [3, 1, 2]]


@pytest.mark.parametrize("name", ["empty_txt_file", "empty_bin_file", "empty_tzip_file", "empty_bzip_file"])
def test_empty_files(name):
    assert x.read(wine(name)).objects == []


@pytest.mark.parametrize(
    "name, match",
    [("empty_cmp_file", "file type"), ("empty_xxxx_file", "file type"), ("templates_bad_file_type1", "file type"),
     ("templates_bad_file_type2", "file type"), ("templates_bad_file_version", "version"),
     ("templates_bad_file_float_size", "float size"), ("templates_parse_error", "unknown template 'foobar'")],
)
def test_bad_files(name, match):
    with pytest.raises(XFileError, match=match):
        x.read(wine(name))


# -- every vector through the user's doors: `kinema info` and `kinema.load` (issue #10) ----------

def _manifest_rows():
    """``(file, expectation)`` of the Wine table in ../shared/corpus/x/MANIFEST.md (46 rows)."""
    import re

    from tests.conftest import SHARED

    path = SHARED / "corpus" / "x" / "MANIFEST.md"
    if not path.is_file():
        return []
    rows = re.findall(r"^\| `wine/([^`]+)` \| \d+ \| `[^`]*` \| (.+) \|$", path.read_text(encoding="utf-8"), re.M)
    return rows


ERRORS = ("PARSEERROR", "BADFILETYPE", "BADFILEVERSION", "BADFILEFLOATSIZE")


def _needs(name: str) -> str | None:
    """The template file Wine registers before reading ``name`` (the manifest's notes)."""
    if name.startswith("object_syntax_string"):
        return "template_syntax_string.x"
    if name.startswith("object_syntax"):
        return "template_syntax_array_mixed.x"
    if name == "object_complex.x":
        return "templates_complex_object.x"
    if name in ("object.x", "compressed_object.x", "object_noname.x"):
        return "template.x"
    return None


def test_the_manifest_lists_all_46_vectors():
    rows = _manifest_rows()
    if not rows:
        shared_path("corpus", "x", "MANIFEST.md")  # skips outside CI when ../shared is absent
    assert len(rows) == 46 and {n for n, _ in rows} == {p.name for p in wine("object").parent.glob("*.x")}


@pytest.mark.shared
@pytest.mark.parametrize("name, expectation", _manifest_rows() or [("object.x", "OK")])
def test_every_wine_vector_gives_its_manifest_verdict_via_kinema_info_and_load(name, expectation, capsys):
    import kinema
    from kinema.cli import main
    from kinema.errors import InputError

    bad = any(e in expectation for e in ERRORS)
    ok = "OK" in expectation or "same data expected" in expectation or "templates for" in expectation or "register before" in expectation
    assert bad != ok, f"cannot read the manifest's verdict {expectation!r}"
    path = wine(name)
    need = _needs(name)
    args = ["info", str(path), "--json"] + (["--templates", str(wine(need))] if need else [])
    rc = main(args)
    out, err = capsys.readouterr()
    if bad:
        assert rc == 2 and out == "" and len(err.strip().splitlines()) == 1 and err.startswith("kinema info: error: "), (rc, err)
    else:
        assert rc == 0, err
        import json

        assert json.loads(out)["warnings"] == []  # the object was read, not skipped
    reg = x.TemplateRegistry.standard()
    if need:
        reg.register(wine(need).read_bytes())
    if bad:
        with pytest.raises(InputError):
            kinema.load(path, templates=reg)
    else:
        assert kinema.load(path, templates=reg).extras.get("warnings", []) == []

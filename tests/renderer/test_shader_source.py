"""The GLSL pre-processor, tested on text (no GL)."""

import pytest

from tagcast.errors import TagcastError
from tagcast.renderer.shader_source import inject_defines, load_shader, resolve_includes, shader_source


def files(**kw):
    def loader(name):
        return kw[name.replace(".", "_")]
    return loader


def test_include_replaces_the_line_and_recurses():
    load = files(a_glsl='x\n#include "b.glsl"\ny', b_glsl="B1\n  #include \"c.glsl\"  // note", c_glsl="C")
    assert resolve_includes(load("a.glsl"), load) == "x\nB1\nC\ny"


def test_file_included_twice_is_inserted_once():
    load = files(b_glsl="B", c_glsl='#include "b.glsl"\nC')
    assert resolve_includes('#include "b.glsl"\n#include "c.glsl"', load) == "B\nC"


def test_include_cycle_and_missing_file_are_clean_errors():
    load = files(a_glsl='#include "b.glsl"', b_glsl='#include "a.glsl"')
    with pytest.raises(TagcastError, match="cycle"):
        resolve_includes('#include "a.glsl"', load)
    with pytest.raises(TagcastError, match="not found"):
        resolve_includes('#include "zz.glsl"', files())


def test_defines_go_after_version_and_skip_false():
    src = "// c\n#version 330 core\nvoid main(){}"
    out = inject_defines(src, {"A": True, "B": False, "C": 2.0, "D": 16, "E": None})
    assert out.split("\n") == ["// c", "#version 330 core", "#define A 1", "#define C 2.0",
                               "#define D 16", "void main(){}"]
    assert inject_defines("void f();", {"X": 1}) == "#define X 1\nvoid f();"
    with pytest.raises(TagcastError):
        inject_defines("#version 330", {"bad name": 1})


def test_the_shipped_shaders_load_and_every_file_explains_its_technique():
    from importlib import resources

    names = sorted(p.name for p in resources.files("tagcast.shaders").iterdir() if p.name.endswith(".glsl"))
    assert "raymarch.frag.glsl" in names
    for name in names:
        text = load_shader(name)
        assert text.lstrip().startswith("//") or text.lstrip().startswith("/*"), name
    full = shader_source("raymarch.frag.glsl", {"MODE_SNAP": True})
    assert "#include" not in full and "#define MODE_SNAP 1" in full
    with pytest.raises(TagcastError, match="missing"):
        load_shader("no_such.glsl")


def test_shading_includes_what_it_uses_and_raymarch_gets_each_file_once():
    from tagcast.renderer.shader_source import shader_source

    shading = shader_source("shading.glsl")
    assert "uniform ivec3 u_shape;" in shading and "bool g_cell_ok" in shading   # from ids.glsl
    raymarch = shader_source("raymarch.frag.glsl", {"MODE_SNAP": True})
    assert raymarch.count("uniform ivec3 u_shape;") == 1
    assert raymarch.count("vec3 phong(") == 1
    # main() reads build ray -> clip -> march -> write
    body = raymarch[raymarch.index("void main()"):]
    order = [body.index(name) for name in ("build_ray(", "clip_ray(", "march(", "write_outputs(")]
    assert order == sorted(order)

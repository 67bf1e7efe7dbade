"""A fast start: ``import shadelab`` and ``shadelab --help`` (and ``shadelab COMMAND --help``) load no
NumPy, SciPy, Numba, llvmlite nor matplotlib; the NumPy path and the op counter load no Numba;
formulas become callable from compiled code once ``shadelab.mathops.jit_ready`` has run
(``shadelab.kernels`` calls it), including formulas defined after it. The lazy top level gives the
same names as the eager one did, and ``shadelab.render`` is both the function and the subpackage in
every import order. Each check runs in a fresh interpreter, where ``sys.modules`` says what was
imported.

Times are measured in docs/benchmarks.md ("Start-up"), never here.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

HEAVY = ("numba", "llvmlite", "matplotlib")
#: what neither ``import shadelab`` nor the CLI's help may load (Pydantic: Typer's coercion of parsed
#: options imports it; the help is answered without parsing)
START = ("numpy", "scipy", "pydantic", *HEAVY)
#: the public names of the package (the eager top level's, before it was made lazy)
PUBLIC = ["DirectionalLight", "Material", "MeasuredBRDF", "PointLight", "ShadelabError", "default_scene",
          "get_material", "get_measured", "get_model", "list_materials", "list_measured", "list_models",
          "load_scene", "render", "save_image", "shade"]


def _run(code: str) -> dict:
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, check=True,
                         timeout=300)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_numpy_path_and_op_counter_without_numba():
    got = _run("""
        import json, sys
        import numpy as np
        import shadelab
        from shadelab.analysis.opcount import count_model

        m = shadelab.get_model("blinn", kd=0.6, ks=0.4, n=20)
        N = np.array([0.0, 0.0, 1.0])
        L = np.array([0.0, 0.6, 0.8])
        V = np.array([0.3, 0.0, np.sqrt(1 - 0.09)])
        value = m.fcos(N, L, V).tolist()
        ops = count_model(m).varying
        print(json.dumps({"value": value, "ops": ops, "loaded": [k for k in HEAVY if k in sys.modules]}))
    """.replace("HEAVY", repr(HEAVY)))
    assert got["loaded"] == []
    # the paper's formula (5) by hand, in its intensity form: kd (N·L) + ks (N·H)^n, H = (L+V)/|L+V|
    L, V = np.array([0.0, 0.6, 0.8]), np.array([0.3, 0.0, np.sqrt(0.91)])
    H = (L + V) / np.linalg.norm(L + V)
    expected = 0.6 * 0.8 + 0.4 * H[2] ** 20
    np.testing.assert_allclose(got["value"], [expected] * 3, rtol=1e-12)
    assert got["ops"]["pow"] == 1 and got["ops"]["sqrt"] == 1  # the counter ran: one power, one normalisation


def test_help_loads_no_numba_nor_matplotlib():
    got = _run("""
        import contextlib, io, json, sys
        from shadelab.surfaces.cli import main
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            try:
                main(["--help"])
            except SystemExit:
                pass
        print(json.dumps({"help": buf.getvalue(), "loaded": [k for k in HEAVY if k in sys.modules]}))
    """.replace("HEAVY", repr(HEAVY)))
    assert got["loaded"] == []
    for command in ("analyze", "render", "compare", "fit", "cost", "simplify"):
        assert command in got["help"]


def test_formulas_before_and_after_jit_ready_compile():
    """A formula defined before Numba is imported and one defined after it are both callable from a
    user's ``numba.njit`` function (the first ``import numba`` runs ``jit_ready``); a lookup-table
    power (a primitive with a deferred overload) too."""
    got = _run("""
        import json, sys
        import numpy as np
        from shadelab import mathops
        from shadelab.mathops import formula, select
        from shadelab.terms.cheap import spec_pow_lut

        @formula
        def early(x):
            return select(x > 0.5, 2.0 * x, x * x)

        assert "numba" not in sys.modules and not mathops._jit_is_ready  # recording imports nothing
        import numba

        assert mathops._jit_is_ready

        @formula
        def late(x):
            return early(x) + 1.0

        @numba.njit
        def run(x):
            return late(x), early(x), spec_pow_lut(x, 100.0)

        print(json.dumps([list(run(0.25)), list(run(0.75)), spec_pow_lut(np.array([0.25, 0.75]), 100.0).tolist()]))
    """)
    a, b, lut = got
    assert a[:2] == [0.0625 + 1.0, 0.0625] and b[:2] == [1.5 + 1.0, 1.5]  # x² below 0.5, 2x above (exact)
    np.testing.assert_allclose([a[2], b[2]], lut, rtol=1e-12)  # compiled table lookup = NumPy's


def _help(argv: list[str]) -> dict:
    return _run(f"""
        import contextlib, io, json, sys
        from shadelab.surfaces.cli import main
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            try:
                main({argv!r})
            except SystemExit:
                pass
        print(json.dumps({{"help": buf.getvalue(), "loaded": [k for k in {START!r} if k in sys.modules]}}))
    """)


def test_import_loads_no_numpy_and_names_load_on_use():
    got = _run("""
        import json, sys
        import shadelab
        before = [k for k in START if k in sys.modules]
        names = sorted(dir(shadelab))
        from shadelab import *  # noqa: F403 - every name of __all__ resolves
        from shadelab.models.registry import get_model as registry_get_model
        from shadelab.illumination import shade as illumination_shade
        print(json.dumps({"before": before, "all": sorted(shadelab.__all__), "dir": names,
                          "same": [shadelab.get_model is registry_get_model, shade is illumination_shade,
                                   shadelab.models.REGISTRY is not None],
                          "numpy_after": "numpy" in sys.modules}))
    """.replace("START", repr(START)))
    assert got["before"] == []
    assert got["all"] == PUBLIC
    assert set(PUBLIC) <= set(got["dir"])  # listed before they are loaded
    assert got["same"] == [True, True, True]  # the objects of the modules that define them; subpackages too
    assert got["numpy_after"]  # using a name loads its module


def test_unknown_attribute_is_an_attribute_error():
    got = _run("""
        import json
        import shadelab
        try:
            shadelab.no_such_name
            out = "no error"
        except AttributeError as exc:
            out = str(exc)
        print(json.dumps([out, hasattr(shadelab, "__wrapped__")]))
    """)
    assert got == ["module 'shadelab' has no attribute 'no_such_name'", False]


#: import orders of ``shadelab.render`` (the function) and ``shadelab.render`` (the subpackage), and what
#: ``f`` is then: the top-level name (the callable subpackage), or the plain function it calls
ORDERS = {
    "top level first": ("import shadelab; f = shadelab.render", "top"),
    "from-import of the function": ("from shadelab import render as f; import shadelab", "top"),
    "subpackage first": ("from shadelab.render import raycast; import shadelab; f = shadelab.render", "top"),
    "submodule first": ("import shadelab.render.gbuffer as g; import shadelab; f = shadelab.render", "top"),
    "function from the subpackage": ("from shadelab.render import render as f; import shadelab", "function"),
}


@pytest.mark.parametrize("order", ORDERS)
def test_render_is_the_function_and_the_subpackage_in_every_order(order):
    got = _run(f"""
        import json, pickle
        {ORDERS[order][0]}
        from shadelab.render import raycast, shade_gbuffer
        import shadelab.render.gbuffer as gb
        from shadelab.render.renderer import render as function
        scene = shadelab.default_scene()
        a = f(scene, width=24, height=16, spp=1, shadows=False)
        b = shadelab.render(scene, width=24, height=16, spp=1, shadows=False)
        c = function(scene, width=24, height=16, spp=1, shadows=False)
        import inspect
        expected = shadelab.render if {ORDERS[order][1]!r} == "top" else function
        print(json.dumps({{
            "same": [f is expected, raycast is gb.raycast, shadelab.render.raycast is raycast,
                     shadelab.render.render is function, pickle.loads(pickle.dumps(f)) is f],
            "equal": [bool((a == c).all()), bool((b == c).all()), a.shape[:2] == (16, 24), float(c.max()) > 0],
            "signature": str(inspect.signature(shadelab.render)) == str(inspect.signature(function)),
        }}))
    """)
    assert got["same"] == [True] * 5
    assert got["equal"] == [True] * 4  # calling the subpackage renders exactly what the function renders
    assert got["signature"]


@pytest.mark.parametrize("argv", [["--help"], ["render", "--help"],
                                  ["fit", "--help"], ["models", "--help"], ["compare", "--help"],
                                  ["cost", "--help"], ["validate", "--help"], ["materials", "--help"],
                                  ["explore", "--help"], ["study", "--help"]])
def test_help_loads_no_numpy(argv):
    got = _help(argv)
    assert "Usage: " in got["help"]
    assert got["loaded"] == []


@pytest.mark.parametrize("command", ["analyze", "render", "fit", "materials", "study"])
def test_command_help_is_what_typer_prints(command, capsys):
    """``shadelab COMMAND --help`` (answered by ``cli.command_help``) prints what Typer's own ``--help``
    option prints (``COMMAND --help --help`` goes through Typer's parser), with the same exit status."""
    from shadelab.surfaces.cli import main

    outputs = []
    for argv in ([command, "--help"], [command, "--help", "--help"]):
        try:
            main(argv)
            code = 0
        except SystemExit as exc:
            code = exc.code
        outputs.append((code, capsys.readouterr()))
    (code_fast, fast), (code_typer, typer_out) = outputs
    assert code_fast == code_typer == 0
    assert fast.out == typer_out.out and fast.err == typer_out.err == ""
    assert f" {command} [OPTIONS]" in fast.out and "--help" in fast.out


def test_a_command_builds_only_its_own_module():
    got = _run("""
        import contextlib, io, json, sys
        from shadelab.surfaces.cli import main
        with contextlib.redirect_stdout(io.StringIO()):
            try:
                main(["models", "--help"])
            except SystemExit:
                pass
        print(json.dumps(sorted(k for k in sys.modules if k.startswith("shadelab.surfaces.commands."))))
    """)
    assert got == ["shadelab.surfaces.commands.models"]


def test_fit_help_states_the_fitting_defaults():
    """``shadelab fit`` writes the fitting module's losses and default grid beside its options (so that
    its help needs no NumPy); they must stay the fitting module's."""
    from shadelab.analysis import fitting
    from shadelab.surfaces.commands import fit

    assert fit.LOSSES == fitting.LOSSES
    assert fit.DEFAULT_GRID == fitting.DEFAULT_GRID
    text = _help(["fit", "--help"])["help"]
    assert "l2_cosine, l2_log, image" in text and "[default: 80.0]" in text and "[default: 16]" in text


def test_the_console_script_exits_quickly_with_the_command_status(tmp_path):
    """``entry`` (the console script) ends the process without the interpreter's teardown once the
    command has returned: the status is the command's (0, or 2 and one error line for a user mistake),
    the output is complete and the exit handlers have run."""
    script = tmp_path / "s.py"
    script.write_text(textwrap.dedent(f"""
        import atexit, sys
        atexit.register(lambda: open({str(tmp_path / "handler_ran")!r}, "w").close())
        sys.argv = ["shadelab"] + sys.argv[1:]
        from shadelab.surfaces.cli import entry
        entry()
    """))
    ok = subprocess.run([sys.executable, str(script), "models"], capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0 and "ggx" in ok.stdout and ok.stderr == ""
    assert (tmp_path / "handler_ran").exists()
    (tmp_path / "handler_ran").unlink()
    bad = subprocess.run([sys.executable, str(script), "render", "--width", "-5", "-o", str(tmp_path / "x.png")],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == ["error: --width must be at least 1 pixel, got -5"]
    assert not (tmp_path / "x.png").exists() and (tmp_path / "handler_ran").exists()

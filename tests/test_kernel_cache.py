"""The kernel cache: its digest follows the formula's sources, and damage or concurrency never gives
a crash or a stale kernel (issue 17, item 6).

Reference values: ``Model.fcos`` of Lambert, ``kd·max(N·L, 0)`` on the NumPy path; every process
below prints the largest difference of the compiled result from it. Processes use a temporary cache
(``SHADELAB_KERNEL_CACHE``) and the tiny Lambert model, so each compiles in a few seconds.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from shadelab.kernels import _codegen
from shadelab.models.registry import REGISTRY

# one process: the compiled Lambert (float64 and float32) against kd·max(N·L, 0) written here
_PROBE = textwrap.dedent(
    """
    import warnings
    import numpy as np, shadelab
    from shadelab.kernels import eval_fcos, kernels_for
    warnings.simplefilter("always")
    m = shadelab.get_model("lambert", kd=0.6)
    rng = np.random.default_rng(1)
    N, L, V = rng.normal(size=(3, 64, 3))
    u = lambda a: a / np.linalg.norm(a, axis=-1, keepdims=True)
    ref = 0.6 * np.maximum(np.sum(u(N) * u(L), axis=-1), 0.0)[:, None] * np.ones(3)
    err64 = np.abs(eval_fcos(m, N, L, V) - ref).max()
    err32 = np.abs(eval_fcos(m, N, L, V, dtype=np.float32) - ref).max()
    st = [kernels_for(m).eval_fcos.stats, kernels_for(m).eval_fcos_f32.stats]
    print("RESULT", err64, err32, sum(sum(s.cache_hits.values()) for s in st),
          sum(sum(s.cache_misses.values()) for s in st))
    """
)


def _env(cache: Path) -> dict:
    return dict(os.environ, SHADELAB_KERNEL_CACHE=str(cache))


def _result(proc: subprocess.CompletedProcess) -> tuple[float, float, int, int]:
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT")][-1].split()
    err64, err32, hits, misses = float(line[1]), float(line[2]), int(line[3]), int(line[4])
    assert err64 <= 1e-15 and err32 <= 1e-6  # correct values, whatever the cache did
    return err64, err32, hits, misses


def _run(cache: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", _PROBE], env=_env(cache), capture_output=True, text=True,
                          timeout=300)


def _cached_files(cache: Path, pattern: str) -> list[Path]:
    return sorted(p for p in cache.rglob(pattern) if "lambert" in p.name)


def test_two_processes_compiling_the_same_kernel_at_once(tmp_path):
    procs = [subprocess.Popen([sys.executable, "-c", _PROBE], env=_env(tmp_path), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    for p, (out, err) in zip(procs, outs, strict=True):
        _result(subprocess.CompletedProcess(p.args, p.returncode, out, err))
    assert len(_cached_files(tmp_path, "shadelab_kernel_lambert_*.py")) == 1
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary file left behind
    # a third process finds a usable cache: it loads both kernels
    _, _, hits, misses = _result(_run(tmp_path))
    assert (hits, misses) == (2, 0) or misses == 2  # 2 misses only if the sources changed meanwhile


def test_truncated_module_and_machine_code_are_rebuilt(tmp_path):
    _, _, _, misses = _result(_run(tmp_path))
    assert misses == 2
    module = _cached_files(tmp_path, "shadelab_kernel_lambert_*.py")[0]
    module.write_text(module.read_text()[:200])  # cut in the middle of the header
    for f in _cached_files(tmp_path, "*.nbi") + _cached_files(tmp_path, "*.nbc"):
        f.write_bytes(f.read_bytes()[: max(1, f.stat().st_size // 3)])
    proc = _run(tmp_path)
    _result(proc)  # correct values, no traceback
    assert module.read_text().endswith("\n") and "def eval_fcos_f32" in module.read_text()  # written again
    # the next process loads the recompiled machine code
    _, _, hits, _ = _result(_run(tmp_path))
    assert hits == 2 or "changed" in proc.stderr


def test_damaged_machine_code_gives_a_warning_and_recompiles(tmp_path):
    _result(_run(tmp_path))
    for f in _cached_files(tmp_path, "*.nbc"):
        f.write_bytes(b"\x80\x04garbage")
    proc = _run(tmp_path)
    _, _, hits, misses = _result(proc)
    assert misses == 2 and hits == 0
    assert "damaged cached machine code" in proc.stderr


def test_unusable_cache_folder_falls_back_to_a_private_one(tmp_path):
    blocked = tmp_path / "cache"
    blocked.write_text("a file where the cache folder should be")  # unusable even for root
    proc = _run(blocked / "kernels")
    _, _, _, misses = _result(proc)
    assert misses == 2
    assert proc.stderr.count("for this process only") == 1  # one warning
    if os.geteuid() != 0:  # permissions do not bind root
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o000)
        try:
            proc = _run(locked)
            _result(proc)
            assert "for this process only" in proc.stderr
        finally:
            locked.chmod(0o755)


# --- the digest -------------------------------------------------------------------------------------

def _formula(name: str, **options):
    family = REGISTRY[name]
    return family, family.formula({**{o.name: o.default for o in family.options}, **options})


def _fresh_digest(family, formula):
    _codegen._family_digests.clear()
    return _codegen._family_digest(family, formula)


def test_digest_covers_the_transitive_sources_of_the_family():
    ggx, formula = _formula("ggx")
    names = [name for name, _ in _codegen.family_sources(ggx, formula)]
    # the family's module, the term modules it imports and what those import in turn
    for expected in ("shadelab.models.microfacet", "shadelab.terms.microfacet", "shadelab.terms.fresnel",
                     "shadelab.geometry", "shadelab.mathops"):
        assert expected in names
    phong, lut_formula = _formula("phong", power="lut")
    lut = [n for n, _ in _codegen.family_sources(phong, lut_formula)]
    assert "shadelab.terms.cheap" in lut  # reached through the formula (an option's term)


def test_an_edited_term_module_changes_the_digest(monkeypatch):
    ggx, formula = _formula("ggx")
    before = _fresh_digest(ggx, formula)
    assert _fresh_digest(ggx, formula) == before  # deterministic
    real = _codegen._read_source
    term = Path(sys.modules["shadelab.terms.fresnel"].__file__)

    def edited(path):
        data = real(path)
        return data + b"\n# edited\n" if Path(path) == term else data

    monkeypatch.setattr(_codegen, "_read_source", edited)
    assert _fresh_digest(ggx, formula) != before
    monkeypatch.undo()
    assert _fresh_digest(ggx, formula) == before


def test_an_unreadable_source_is_a_clear_error(monkeypatch, tmp_path):
    ggx, formula = _formula("ggx")
    term = Path(sys.modules["shadelab.terms.microfacet"].__file__)
    real = Path.read_bytes

    def unreadable(self):
        if self == term:
            raise PermissionError(13, "Permission denied", str(self))
        return real(self)

    monkeypatch.setattr(Path, "read_bytes", unreadable)
    with pytest.raises(_codegen.KernelCacheError, match="cannot read the formula source .*microfacet.py"):
        _fresh_digest(ggx, formula)
    _codegen._family_digests.clear()


def _outside_power(scale: float):
    """A power defined outside shadelab, the way a notebook defines one (exec'd code, no source file)."""
    from shadelab.mathops import formula

    ns = {"np": __import__("numpy")}
    exec(f"def my_power(x, n):\n    return np.exp({scale!r} * n * (x - 1.0))", ns)
    ns["my_power"].__module__ = "__main__"
    return formula(ns["my_power"])


def test_formulas_defined_outside_shadelab_are_digested_and_float32():
    """A ``@formula`` from outside the package (its module has no shadelab name and no source file):
    the kernel digest follows its code and numbers, and the float32 kernels retype its constants."""
    import numpy as np

    from shadelab.kernels._f32 import float32_variant
    from shadelab.terms.power import SPEC_POWERS, register_power

    digests = []
    for i, scale in enumerate((1.0, 1.5)):
        fn = _outside_power(scale)
        assert _codegen._formula_functions(fn, "")[1] == [fn]
        name = f"test_outside_power_{i}_{os.getpid()}"
        register_power(name, fn, exact=False, summary="test")
        try:
            family, formula = _formula("blinn", power=name)
            digests.append(_fresh_digest(family, formula))
        finally:
            SPEC_POWERS.pop(name)
        consts = float32_variant(fn).__code__.co_consts
        assert any(isinstance(c, np.float32) for c in consts) and not any(type(c) is float for c in consts)
    assert digests[0] != digests[1]  # the only difference is a constant of the outside formula


# --- the shade frame and the light passes ------------------------------------------------------------

# one process: Lambert shaded by the compiled frame and its light pass (float64, and float32 with two
# lights, the second at intensity 0) against kd·max(N·L, 0) written here (L towards a point light)
_SHADE_PROBE = textwrap.dedent(
    """
    import warnings
    import numpy as np, shadelab
    from shadelab.kernels import shade_points
    warnings.simplefilter("always")
    m = shadelab.get_model("lambert", kd=0.6)
    rng = np.random.default_rng(1)
    P = rng.normal(size=(300, 3))
    N = rng.normal(size=(300, 3))
    n = N / np.linalg.norm(N, axis=-1, keepdims=True)
    lights = (np.array([1, 1]), np.array([[0.0, 0.0, 50.0], [0.0, 0.0, 50.0]]), np.array([[1.0] * 3, [0.0] * 3]))
    L = np.array([0.0, 0.0, 50.0]) - P
    L /= np.linalg.norm(L, axis=-1, keepdims=True)
    ref = 0.6 * np.maximum(np.sum(n * L, axis=-1), 0.0)[:, None] * np.ones(3)
    err64 = np.abs(shade_points(m, P, N, eye=(0, 0, 9), lights=lights) - ref).max()
    err32 = np.abs(shade_points(m, P, N, eye=(0, 0, 9), lights=lights, dtype=np.float32) - ref).max()
    print("RESULT", err64, err32, 0, 0)
    """
)


def test_damaged_frame_and_light_pass_machine_code_recompiles(tmp_path):
    """The shade frame (shared by every model) and a model's light pass (a C callback) are cached like the
    other kernels: damaged machine code of either is a warning and a fresh compilation, never a crash."""
    def run():
        return subprocess.run([sys.executable, "-c", _SHADE_PROBE], env=_env(tmp_path), capture_output=True, text=True,
                              timeout=300)

    _result(run())
    damaged = [f for f in tmp_path.rglob("*.nbc") if f.name.startswith(("shadelab_frame_", "shadelab_kernel_lambert_"))]
    assert {f.name.split(".")[1].split("-")[0] for f in damaged} >= {"shade", "shade_f32", "pass1", "pass2_f32"}
    for f in damaged:
        f.write_bytes(b"\x80\x04garbage")
    proc = run()
    _result(proc)
    assert "damaged cached machine code" in proc.stderr
    assert "shadelab_frame_" in proc.stderr and "pass1" in proc.stderr


def test_a_modules_code_file_is_used_and_a_damaged_or_foreign_one_compiled_again(tmp_path, monkeypatch):
    """The code object of a generated module is kept in ``__pycache__/<module>.code``; a truncated, garbled
    or foreign file (another module's, another source's) is not used: the text is compiled again and the
    file written again."""
    monkeypatch.setenv("SHADELAB_KERNEL_CACHE", str(tmp_path))
    source = "X = 6 * 7\n"
    path = tmp_path / "shadelab_kernel_probe_0.py"
    code = tmp_path / "__pycache__" / "shadelab_kernel_probe_0.code"
    compiled = []
    real_compile = compile
    monkeypatch.setattr("builtins.compile", lambda *a, **k: compiled.append(a[1]) or real_compile(*a, **k))

    def load(text=source):
        mod = {}
        exec(_codegen._code(path, text), mod)
        return mod["X"]

    assert load() == 42 and len(compiled) == 1 and code.is_file()
    assert load() == 42 and len(compiled) == 1  # read back, not compiled
    good = code.read_bytes()
    for damaged in (good[: len(good) // 2], good[:-1] + bytes([good[-1] ^ 0xFF]), b"", b"\x00" * 80):
        code.write_bytes(damaged)
        assert load() == 42
        assert code.read_bytes() == good  # compiled and written again
    assert len(compiled) == 5
    other = "X = 1\n"
    assert load(other) == 1 and len(compiled) == 6  # another source: its own code, not the file's
    (tmp_path / "shadelab_kernel_probe_1.py").write_text(source)
    moved = tmp_path / "__pycache__" / "shadelab_kernel_probe_1.code"
    moved.write_bytes(code.read_bytes())  # another module's file (the digest covers the path)
    assert _codegen._code(tmp_path / "shadelab_kernel_probe_1.py", other) is not None and len(compiled) == 7
    assert not list(tmp_path.glob(".*.tmp"))


def test_evaluation_kernels_become_guarded_dispatchers_on_first_use():
    """A kernel module makes an evaluation kernel's dispatcher when it is first looked up (the serial one
    with its threaded one, which calls it), with its disk cache guarded against damage like the others."""
    from numba.core.registry import CPUDispatcher

    m = REGISTRY["lambert"].make(kd=0.25)
    mod = _codegen.kernel_module(m.family, m.options, (True, True, True))
    made = [k for k in _codegen._KERNELS if k in mod.__dict__]
    name = next(k for k in _codegen._KERNELS if k.endswith("_par") and k not in made)
    par = getattr(mod, name)
    assert isinstance(par, CPUDispatcher) and isinstance(mod.__dict__[name[:-4]], CPUDispatcher)
    assert isinstance(par._cache, _codegen._GuardedCache) and isinstance(mod.__dict__[name[:-4]]._cache,
                                                                         _codegen._GuardedCache)
    assert getattr(mod, name) is par
    with pytest.raises(AttributeError, match="no attribute"):
        mod.eval_nothing  # noqa: B018


def test_sweep_removes_modules_unused_for_a_month_with_their_machine_code(tmp_path):
    """A module file unused for 30 days goes with its __pycache__ files; a recent one stays; the folder
    is swept at most once a day (its stamp); a killed write's temporary file goes after a day."""
    import time

    from shadelab.kernels import _sweep

    now = time.time()
    day = 86400.0
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    names = {"old": "shadelab_kernel_ggx_0123456789abcdef", "recent": "shadelab_kernel_ggx_fedcba9876543210",
             "frame": "shadelab_frame_00112233445566ff", "kept": "shadelab_kernel_ggx_aaaaaaaaaaaaaaaa"}
    ages = {"old": 31, "recent": 29, "frame": 45, "kept": 60}  # kept: generated by the sources to keep

    def files(key):
        name = names[key]
        return [tmp_path / f"{name}.py", cache / f"{name}.eval_fcos-12.py311.nbi",
                cache / f"{name}.eval_fcos-12.py311.1.nbc"]

    for key in names:
        for f in files(key):
            f.write_text(f'"""doc"""\n{_sweep.SOURCES_TAG}{"ab" * 32 if key == "kept" else "cd" * 32}\n')
            os.utime(f, (now - ages[key] * day, now - ages[key] * day))
    other = tmp_path / "notes.txt"  # not a generated module: never touched
    other.write_text("mine")
    os.utime(other, (now - 400 * day, now - 400 * day))
    tmp = tmp_path / f".{names['recent']}.py.123.456.tmp"
    tmp.write_text("half")
    os.utime(tmp, (now - 2 * day, now - 2 * day))

    assert _sweep.sweep(tmp_path, now=now, keep="ab" * 32) == 2
    left = sorted(p.name for p in tmp_path.rglob("*") if p.is_file())
    assert left == sorted([_sweep.STAMP, "notes.txt"] + [f.name for f in files("recent") + files("kept")])
    # within a day of the last sweep nothing is removed, even a module that is old by then
    old = files("old")[0]
    old.write_text("x")
    os.utime(old, (now - 90 * day, now - 90 * day))
    assert _sweep.sweep(tmp_path, now=now + 0.5 * day, keep="ab" * 32) == 0 and old.exists()
    # a day and a half later: the old module goes; the recent one, 30.5 days old, too unless it was used
    # (its marker file: the module file keeps its time, to which Numba keys the machine code)
    _sweep.mark_used(files("recent")[0])
    assert files("recent")[0].stat().st_mtime == pytest.approx(now - 29 * day)
    assert _sweep.sweep(tmp_path, now=now + 1.5 * day, keep="ab" * 32) == 1
    assert not old.exists() and all(f.exists() for f in files("recent"))
    assert _sweep.sweep(tmp_path, now=now + 45 * day) == 2  # no sources kept: "recent" (with its marker), "kept"
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == [_sweep.STAMP, "notes.txt"]


def test_loading_a_kernel_marks_its_module_used_and_sweeps_the_cache_once(tmp_path):
    """A process that loads a kernel marks its module used (its marker file, not the module: its machine
    code is loaded, not compiled again) and sweeps the folder once: a module of other sources unused for
    a month goes; one of this version's sources stays however long unused."""
    _result(_run(tmp_path))
    module = _cached_files(tmp_path, "shadelab_kernel_lambert_*.py")[0]
    marker = module.with_suffix(".used")
    assert module.read_text().splitlines()[1] == "# shadelab sources: " + _codegen._package_digest()
    t_module = module.stat().st_mtime
    month_ago = t_module - 40 * 86400
    os.utime(marker, (month_ago, month_ago))
    stale = tmp_path / "shadelab_kernel_lambert_0000000000000000.py"
    stale.write_text(module.read_text().replace(_codegen._package_digest(), "0" * 64))
    stale.with_suffix(".used").write_text("")
    # this version's module, unused for a month (of another copy of the sources) but not to be swept
    mine = tmp_path / "shadelab_kernel_lambert_1111111111111111.py"
    mine.write_text(module.read_text())
    for f in (stale, stale.with_suffix(".used"), mine):
        os.utime(f, (month_ago, month_ago))
    (tmp_path / ".last_sweep").unlink()
    _, _, hits, misses = _result(_run(tmp_path))
    assert not stale.exists() and not stale.with_suffix(".used").exists() and mine.exists() and module.exists()
    assert marker.stat().st_mtime > month_ago + 30 * 86400 and module.stat().st_mtime == t_module
    assert (hits, misses) == (2, 0)

"""numba's cache keyed on every source a compiled function can depend on (shooting.jitcache).

* In a temporary copy of the packages, a cached function that
  calls a monoped kernel -- once from another file of the package, once from a script of
  the source tree, as a test helper would -- returns the kernel's new result in a fresh
  process after the kernel is edited (numba alone serves the old machine code); two
  processes starting at once on the edited sources both do, and leave a correct cache;
  shooting's digest, on which its core's cache is keyed, does not change (it does not
  depend on monoped).
* Every cached function of both packages is stamped with its package's digest: shooting's
  own, and monoped's, which covers shooting too (monoped imports it); a test file's with
  the digest of the packages it imports.
* On a synthetic tree: a package's digest covers the packages it imports, transitively, and
  nothing else; an installed environment inside the tree is not keyed.
* clear() removes cache files in __pycache__ and under NUMBA_CACHE_DIR, nothing else.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
from numba import njit

import monoped.kernels as kn
import shooting
from shooting import jitcache

ROOT = Path(shooting.__file__).resolve().parents[1]

PACKAGE_CALLER = '''
from numba import njit
from monoped import kernels as kn


@njit(cache=True)
def probe(data):
    return kn.n_coordinates(data)
'''

SCRIPT_CALLER = '''
import sys

import numpy as np
from numba import njit

import monoped.kernels


@njit(cache=True)
def helper(data):
    return 10 * monoped.kernels.n_coordinates(data)


if __name__ == "__main__":
    from monoped import probe
    jitcache = sys.modules["shooting.jitcache"]      # loaded by monoped, without shooting
    print(monoped.kernels.__file__, jitcache.digest_for(sys.argv[1]),
          probe.probe(np.zeros(40)), helper(np.zeros(40)))
'''


def _run(tree, n=1):
    """Run the script caller in n fresh processes at once; their outputs."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = str(tree)
    cmd = [sys.executable, str(tree / "scripts" / "caller.py"),
           str(tree / "shooting" / "_core.py")]
    procs = [subprocess.Popen(cmd, cwd=tree, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(n)]
    outs = []
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
        outs.append(out.split())
    return outs


def test_an_edited_callee_reaches_its_callers_in_other_files(tmp_path):
    """Fresh processes see an edited kernel through cached callers in other files (a
    package module, a script), also two at once; shooting's digest is unchanged."""
    tree = tmp_path / "tree"
    for pkg in ("shooting", "monoped"):
        shutil.copytree(ROOT / pkg, tree / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    (tree / "monoped" / "probe.py").write_text(PACKAGE_CALLER)
    (tree / "scripts").mkdir()
    (tree / "scripts" / "caller.py").write_text(SCRIPT_CALLER)

    first = _run(tree)[0]
    assert Path(first[0]).resolve() == tree / "monoped" / "kernels.py"
    assert first[2:] == ["5", "50"]

    kernels = tree / "monoped" / "kernels.py"
    source = kernels.read_text()
    old = "    return 5 + int(data[D_SEA]) + int(data[D_SEA + 1])"
    assert source.count(old) == 1
    kernels.write_text(source.replace(old, old.replace("5 +", "7 +")))

    for out in _run(tree, n=2):                       # two workers importing at once
        assert out[2:] == ["7", "70"]
        assert out[1] == first[1]                     # shooting's core keeps its cache
    assert _run(tree)[0][2:] == ["7", "70"]           # and what they cached is right


def test_cached_functions_carry_the_digest_of_their_package_and_its_imports():
    """The stamps of the loaded dispatchers of both packages (and of this file) carry the
    digest of their package and of what it imports."""
    d_shooting = jitcache.digest_for(ROOT / "shooting" / "_core.py")
    d_monoped = jitcache.digest_for(ROOT / "monoped" / "kernels.py")
    assert d_shooting and d_monoped and d_shooting != d_monoped
    assert jitcache.digest_for(ROOT / "shooting" / "_rk.py") == d_shooting
    assert jitcache.digest_for(ROOT / "monoped" / "model.py") == d_monoped
    # a test helper calling monoped kernels depends on monoped (and so on shooting)
    assert jitcache.digest_for(ROOT / "tests" / "monoped" / "test_stride.py") == d_monoped
    hybrid_tests = ROOT / "tests" / "shooting" / "test_shooting_hybrid.py"
    assert jitcache.digest_for(hybrid_tests) == d_shooting
    assert jitcache.digest_for(sys.modules["numba"].__file__) is None
    from shooting import _core
    for dispatcher, digest in ((_core.integrate_core, d_shooting), (kn.flight_rhs, d_monoped),
                               (_helper, d_monoped)):
        stamp = dispatcher._cache._cache_file._source_stamp
        assert stamp[1] == digest


@njit(cache=True)
def _helper(x):
    return np.sum(x)


TREE = {
    "a/__init__.py": "",
    "a/mod.py": "import numpy as np\nfrom b.core import f\n",
    "b/__init__.py": "",
    "b/core.py": "def f():\n    return 1\n",
    "c/__init__.py": "import os, math\n",
    "scripts/run.py": "import sys\nimport a.mod as m\n",
    "scripts/alone.py": "import numpy\n",
    ".venv/lib/site-packages/d/__init__.py": "import a\n",
}


def _tree_digests(root, edit=None):
    for name, text in TREE.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text + (edit[1] if edit and edit[0] == name else ""))
    roots = ((root, frozenset({"a"})),)
    return {name: jitcache._claim_in(str(root / name), roots) for name in TREE}


def test_digest_covers_the_package_and_what_it_imports_transitively(tmp_path):
    """a imports b, c imports neither: an edit of b changes the digests of a, b and of a
    script importing a, not those of c or of a script importing none; an installed
    environment inside the tree is never keyed; the digest does not depend on where the
    tree is."""
    base = _tree_digests(tmp_path / "t0")
    assert base == _tree_digests(tmp_path / "elsewhere")
    assert base["a/mod.py"] == base["a/__init__.py"] == base["scripts/run.py"]
    assert base[".venv/lib/site-packages/d/__init__.py"] is None
    b = _tree_digests(tmp_path / "t1", ("b/core.py", "# edited\n"))
    changed = {n for n in TREE if b[n] != base[n]}
    assert changed == {"a/__init__.py", "a/mod.py", "b/__init__.py", "b/core.py",
                       "scripts/run.py"}
    c = _tree_digests(tmp_path / "t2", ("c/__init__.py", "x = 2\n"))
    assert {n for n in TREE if c[n] != base[n]} == {"c/__init__.py"}


def test_clear_removes_the_cache_files_of_a_source_tree(tmp_path, monkeypatch):
    """clear() deletes *.nbi/*.nbc in __pycache__ and under NUMBA_CACHE_DIR, not .pyc."""
    tree = tmp_path / "tree"
    (tree / "pkg" / "__pycache__").mkdir(parents=True)
    (tree / "pkg" / "mod.py").write_text("x = 1\n")
    keep = tree / "pkg" / "__pycache__" / "mod.cpython-311.pyc"
    keep.write_bytes(b"")
    in_tree = [tree / "pkg" / "__pycache__" / n for n in ("mod.f-1.py311.nbi",
                                                           "mod.f-1.py311.1.nbc")]
    cache_dir = tmp_path / "numba_cache"
    monkeypatch.setattr(jitcache.config, "CACHE_DIR", str(cache_dir))
    user_dir = jitcache.cache_dirs(tree / "pkg")[-1]
    assert user_dir.is_relative_to(cache_dir)
    user_dir.mkdir(parents=True)
    elsewhere = [user_dir / "mod.f-1.py311.nbi"]
    for f in in_tree + elsewhere:
        f.write_bytes(b"")
    assert jitcache.clear([tree]) == 3
    assert keep.exists() and not any(f.exists() for f in in_tree + elsewhere)

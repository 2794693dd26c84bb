"""shooting.warmup: numba's cache filled by a child process beside this one."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = """
import sys
from shooting.warmup import cached, compile_in_parallel
here = ["shooting.examples:ball_rhs"]
child = ["shooting.examples:ball_ground_guard", "shooting.examples:ball_bounce_jump"]
cold = sys.argv[1] == "cold"
assert cached(child) is not cold
started = []
compile_in_parallel([here, child], processes=2, announce=started.append)
assert started == ([1] if cold else []), started
# the child's kernels were compiled by the child: this process finds them in the cache
assert cached(child)
print("ok")
"""


def test_a_child_compiles_its_group_into_the_cache_and_a_filled_cache_starts_none(tmp_path):
    """On an empty cache (a temporary NUMBA_CACHE_DIR) the second group is compiled by a
    child: this process, which never compiled it, then loads it from the cache; a second
    process on the filled cache finds every group cached and starts no child."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    for state in ("cold", "warm"):
        out = subprocess.run([sys.executable, "-c", SCRIPT, state], cwd=ROOT, env=env,
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]


def test_a_group_without_kernels_is_never_taken_for_cached():
    """A group of modules only cannot be probed without importing (compiling) them: it is
    not cached, so it always gets its child."""
    from shooting.warmup import cached

    assert not cached(["shooting._points"])

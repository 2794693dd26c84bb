"""``monoped-opt`` with faults injected, for tests/helpers/fault_census.py and
tests/monoped/test_faults.py.

    python tests/helpers/faultshim.py ARGS...            (the arguments of monoped-opt)

Environment:

* ``FAULT_SIGNAL=SIGTERM@N`` (or SIGINT, SIGKILL): the process sends itself the signal
  right after its N-th write under ``FAULT_WATCH`` (a folder): a file opened for
  writing, a rename, a link, an unlink, a mkdir or rmdir there, counted in this process
  only. ``FAULT_COUNT=PATH`` writes the number of such writes to PATH at the end.
* ``FAULT_STAND_IN=1``: no solver. ``run`` gets a certified optimum of the right shapes
  at once; ``study`` runs in this process (``study.workers`` aside) with a stand-in of
  each point's task that certifies every start, its COT a function of the speed and of
  the start (a warm start from a donor reaches the donor's basin, 1 % lower), each
  result, trajectory and motion carrying one token (``FAULT_SLEEP=S``: each task sleeps
  S seconds first, so that a kill can land anywhere).

Everything else is monoped-opt as installed: its signal handlers, its files, its exit
status.
"""

from __future__ import annotations

import signal

# until monoped-opt's own first instruction installs its handlers (which unblocks them),
# SIGINT and SIGTERM wait: the stand-in's imports below come before it here, not in
# monoped-opt
signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})

import builtins  # noqa: E402
import io  # noqa: E402
import os  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import uuid  # noqa: E402
from pathlib import Path  # noqa: E402
from types import SimpleNamespace  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
MAIN = os.getpid()
WATCH = os.environ.get("FAULT_WATCH")
WATCH = os.path.abspath(WATCH) if WATCH else None
SIGNAL, AT = None, None
if os.environ.get("FAULT_SIGNAL"):
    name, at = os.environ["FAULT_SIGNAL"].split("@")
    SIGNAL, AT = getattr(signal, name), int(at)
_count = [0]


def _watched(path: object) -> bool:
    if WATCH is None or isinstance(path, int):
        return False
    try:
        return os.path.abspath(os.fsdecode(path)).startswith(WATCH)
    except (TypeError, ValueError):
        return False


def _wrote() -> None:
    """One write done: the signal if it is the N-th."""
    if os.getpid() != MAIN:
        return
    _count[0] += 1
    if SIGNAL is not None and _count[0] == AT:
        os.kill(os.getpid(), SIGNAL)


def _wrap(fn, writes):  # noqa: ANN001, ANN202
    def wrapper(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        mine = writes(*args, **kwargs)
        try:
            return fn(*args, **kwargs)
        finally:
            if mine:
                _wrote()
    return wrapper


def _opens_for_writing(file, mode="r", *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
    return _watched(file) and any(c in str(mode) for c in "wax+")


def _os_open_writes(path, flags, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
    return _watched(path) and bool(flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT))


def _first_watched(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
    return any(_watched(a) for a in args[:2])


def install_writes() -> None:
    builtins.open = io.open = _wrap(io.open, _opens_for_writing)
    os.open = _wrap(os.open, _os_open_writes)
    for name in ("replace", "rename", "link", "unlink", "remove", "mkdir", "rmdir"):
        setattr(os, name, _wrap(getattr(os, name), _first_watched))


# -- the stand-in solver ----------------------------------------------------------------------


def _guess(hip: str, leg: str, grid: tuple[int, int, int] = (2, 2, 2)):  # noqa: ANN202
    from monoped.model import Monoped
    from shooting.guess import Guess

    model = Monoped(hip, leg)
    return model, Guess([np.full((n + 1, model.nx), 0.5) for n in grid],
                        [np.zeros((n + 1, model.nu)) for n in grid],
                        np.full(model.np, 0.5), np.array([0.3, 0.3, 0.3]))


def stand_in_stride(config, warm_start=None, log=print, **kwargs):  # noqa: ANN001, ANN003, ANN201
    """A certified optimum of the config's monoped at once (:func:`monoped.solve.solve_stride`'s
    result, the shapes write_result and the summary read)."""
    m, p = config.model, config.problem
    model, sol = _guess(m.hip, m.leg)
    t = np.linspace(0.0, 0.9, 10)
    sim = SimpleNamespace(t=t, x=np.full((10, model.nx), 0.5),
                          phase=np.repeat([0, 1, 2], [3, 4, 3]), t_events=np.array([0.3, 0.6]),
                          phases=[SimpleNamespace(index=i, t0=0.3 * i,
                                                  t_steps=t[[0, 3, 7][i]:[3, 7, 10][i]])
                                  for i in range(3)])
    report = {"configuration": {"hip": m.hip, "leg": m.leg}, "cost": p.cost,
              "velocity": p.velocity, "status": "Solve_Succeeded", "success": True,
              "certified": True, "cot": 0.2 + 0.01 * p.velocity, "cot_smoothed": 0.2,
              "costs": {}, "parameters": {"k_l": 30.0}, "apex_height": 1.1,
              "phase_durations": {"descent": 0.3, "stance": 0.3, "ascent": 0.3},
              "stride_time": 0.9, "iterations": 1,
              "timing": {"compile": 0.0, "evaluation": 0.0, "ipopt": 0.0, "total": 0.0},
              "stages": [{"name": "stand-in"}], "n_steps": [2, 2, 2],
              "energy_balance_residual": 0.0, "resimulation_max_error": 0.0,
              "contact_drift": 0.0, "peak_friction_ratio": 0.1,
              "touchdown_foot_velocity": -0.1, "coordinates": list(model.coordinates),
              "certificate": {"success": True, "checks": {}, "reasons": []},
              "intervals": {"descent": 2, "stance": 2, "ascent": 2},
              "discretization_error": None, "discretization": None,
              "token": uuid.uuid4().hex}
    best = SimpleNamespace(label="start 1", certified=True, report=report,
                           homotopy=SimpleNamespace(result=SimpleNamespace(solution=sol),
                                                    seconds=0.0),
                           certificate=SimpleNamespace(simulation=sim))
    log("stand-in solve")
    return best, [best]


def stand_in_task(task):  # noqa: ANN001, ANN201
    """A study point's task (:func:`monoped.continuation.solve_task`), certified at once:
    COT 0.2 + 0.01 v from the built-in guess, 0.001 lower from any donor (another basin,
    reached once); a grid refinement keeps the COT, its result marked refined."""
    from monoped.continuation import origin_label

    time.sleep(float(os.environ.get("FAULT_SLEEP", "0")))
    v, cost = float(task["velocity"]), task["cost"]
    hip, leg = task["configuration"].split("/")
    donor, refine = task.get("donor"), task.get("refine")
    origin = task.get("donor_origin") if donor else task.get("cold_origin", {"kind": "cold"})
    cot = 0.2 + 0.01 * v - (0.001 if donor else 0.0)
    if refine is not None:         # the point's optimum, its grid refined: the same COT
        origin, cot = task.get("refine_origin", {"kind": "refine"}), float(refine["cot"])
    label = origin_label(origin)
    _, sol = _guess(hip, leg)
    token = uuid.uuid4().hex
    doc = {"configuration": {"hip": hip, "leg": leg}, "cost": cost, "velocity": v,
           "status": "Solve_Succeeded", "success": True, "certified": True, "cot": cot,
           "costs": {cost: cot}, "start": label, "origin": origin, "solution": sol.to_dict(
               ("descent", "stance", "ascent")), "coordinates": ["x"], "initial_state": [0.0],
           "controls": {ph: {"times": [0.0, 1.0], "values": [[0.0], [0.0]]}
                        for ph in ("descent", "stance", "ascent")},
           "parameters": {}, "phase_durations": {}, "sensitivities": {"token": token},
           "token": token}
    if refine is not None:
        doc.update(discretization={"converged": True, "rounds": [], "reason": ""},
                   discretization_error=1e-4, intervals={"descent": 3, "stance": 3,
                                                         "ascent": 3})
    buf = io.BytesIO()
    np.savez(buf, token=np.array(token))
    attempt = {"label": label, "origin": origin, "status": doc["status"], "certified": True,
               "cot": cot,
               "seconds": 0.0, "iterations": 1, "reasons": []}
    rank = task.get("incumbent")
    if refine is None and rank is not None and not (rank[0] or cot < rank[1] * (1 - 1e-4)):
        return {"attempts": [attempt], "best": None}
    return {"attempts": [attempt], "best": {"result": doc, "trajectory": buf.getvalue()}}


def install_stand_in() -> None:
    import monoped.point_sensitivities
    import monoped.solve
    import monoped.study

    monoped.solve.solve_stride = stand_in_stride
    monoped.point_sensitivities.optimum_sensitivities = \
        lambda config, best: ({"velocity": 0.1, "parameters": {"m1": 0.2}}, None)
    monoped.study.solve_task = stand_in_task
    monoped.study.warm_up = lambda config, log=None: 0.0
    monoped.study.make_executor = lambda config: monoped.study.InlineExecutor()


def _unblocking_install() -> dict:
    """monoped.signals.install, then the signals that waited are delivered."""
    previous = _install()
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    return previous


def main() -> int:
    global _install
    import monoped.signals

    _install = monoped.signals.install
    monoped.signals.install = _unblocking_install
    if os.environ.get("FAULT_STAND_IN"):
        install_stand_in()
    if WATCH is not None:
        install_writes()
    sys.argv[0] = "monoped-opt"
    from monoped.cli import main as cli

    if os.environ.get("FAULT_COUNT"):       # monoped-opt ends with os._exit
        real_exit = os._exit

        def counted_exit(status: int) -> None:
            Path(os.environ["FAULT_COUNT"]).write_text(str(_count[0]))
            real_exit(status)

        os._exit = counted_exit
    status = cli()          # (an older monoped-opt returns)
    if os.environ.get("FAULT_COUNT"):
        Path(os.environ["FAULT_COUNT"]).write_text(str(_count[0]))
    return status


if __name__ == "__main__":
    sys.exit(main())

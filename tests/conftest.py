"""The suite's numba cache filled on every core before the first test: on a fresh machine
(CI) the shooting core and the monoped's kernels compile in two processes at once
(monoped.warmup), not one after another inside the first tests that need them."""


def pytest_sessionstart(session) -> None:
    from monoped.warmup import compile_all

    compile_all()

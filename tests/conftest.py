"""The suite's numba cache filled on every core before the first test: on a fresh machine
(CI) the shooting core and the monoped's kernels compile in two processes at once
(monoped.warmup), not one after another inside the first tests that need them; and
Ctrl-C's default restored where the suite inherited it ignored."""


def pytest_sessionstart(session) -> None:
    import signal

    from monoped.warmup import compile_all

    # A suite started in the background of a non-interactive shell inherits SIGINT
    # ignored, and so would every command it starts (`monoped.signals` keeps an inherited
    # ignore): the interrupt tests send the commands a Ctrl-C that needs its default.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)

    compile_all()

"""monoped.discretization's bookkeeping of the rounds of a grid refinement."""

import gc
import types

from monoped import discretization
from monoped.knobs import Stage


class _Result:
    """A stand-in for an OcpResult: only its identity and solution are read."""

    def __init__(self, tag: int) -> None:
        self.solution = tag


def test_a_rounds_certificate_is_its_own_when_a_freed_round_had_its_address(monkeypatch):
    """An ``id`` is unique only among live objects: a round's result freed before the next
    round's is made often hands that one its address. The certificate measured of the
    freed one must not be taken for the new one's (on CI, a confirming round was reported
    with the COT of the round two before it, and its energy balance from its own
    solution against that other round's re-simulation failed)."""
    made = []

    def certify(nlp, solution, options, **_):
        made.append(solution)
        return types.SimpleNamespace(success=True, simulation=solution)

    monkeypatch.setattr(discretization, "certify", certify)
    hom = types.SimpleNamespace(nlp=object(), spec=None)
    grids = discretization.StrideGrids(
        model=None, hom=hom, physics=lambda sol, c: {"cot": float(sol), "certified": True,
                                     "certificate": {"reasons": []}},
        stage=Stage("cost"), solver=None, certificate=None, log=print)
    for tag in range(50):
        r = _Result(tag)
        value, cert = grids.measure(None, r)
        assert value == float(tag) and cert.simulation == tag
        del r
        gc.collect()
    assert made == list(range(50))
    # the test tests something: a freed stand-in's address is taken by the next one
    addresses = set()
    for _ in range(50):
        addresses.add(id(_Result(0)))
    assert len(addresses) < 50

"""monoped.warmup's groups against the kernels monoped has."""

from monoped.warmup import GROUPS
from shooting.warmup import contract_kernels


def test_the_groups_name_every_kernel_once():
    """Each kernel of the contract in monoped.kernels is in exactly one group (a kernel
    added to the module and left out would compile on first use, one core busy; one in
    both groups would compile twice at once)."""
    named = [t.split(":")[1] for g in GROUPS for t in g if t.startswith("monoped.kernels:")]
    assert sorted(named) == sorted(contract_kernels("monoped.kernels"))

"""shooting/_numba_compat.py: the numba internals behind one module, checked at import.

Another numba version than the one the internals were written for is refused with a
message that says what to install (or warned about when SHOOTING_NUMBA_UNCHECKED is set);
the first-class function struct that contract.py fills by field name has those fields;
and no other source file of the project imports a numba internal.
"""

import re
from pathlib import Path

import pytest

from shooting import _numba_compat as compat
from shooting.contract import KERNEL_TYPE

ROOT = Path(__file__).resolve().parents[2]


def test_another_numba_version_is_refused_with_what_to_install(monkeypatch):
    """A numba outside 0.68.x is refused with the version range to install."""
    monkeypatch.delenv(compat.ENV_VARIABLE, raising=False)
    compat.check_version("0.68.9")
    for other in ("0.69.0", "0.67.1", "1.0.0", "dev"):
        with pytest.raises(ImportError, match=r"written for numba 0\.68\.x.*numba>=0\.68,<0\.69"):
            compat.check_version(other)


def test_the_environment_variable_turns_the_refusal_into_a_warning(monkeypatch):
    """The environment variable turns the version refusal into a warning."""
    monkeypatch.setenv(compat.ENV_VARIABLE, "1")
    with pytest.warns(RuntimeWarning, match="numba 0.70.0 is installed"):
        compat.check_version("0.70.0")


def test_the_function_struct_has_the_fields_contract_writes():
    """numba's first-class function struct has the fields the contract writes."""
    compat.check_function_struct(KERNEL_TYPE)
    with pytest.raises(ImportError, match="first-class function struct"):
        compat.check_function_struct(KERNEL_TYPE, ("c_addr", "jit_addr", "py_addr"))


def test_no_other_file_imports_numba_internals():
    """Only the compat module imports numba internals."""
    internal = re.compile(r"^\s*(from|import)\s+numba\.(core|misc|extending|experimental)",
                          re.M)
    offenders = [str(p.relative_to(ROOT)) for d in ("shooting", "monoped", "examples")
                 for p in (ROOT / d).glob("*.py")
                 if p.name != "_numba_compat.py" and internal.search(p.read_text())]
    assert offenders == []


def test_jitcache_and_the_package_share_one_compat_module():
    """jitcache and the package use one and the same compat module."""
    import sys

    from shooting import jitcache

    assert jitcache._compat is sys.modules["shooting._numba_compat"] is compat

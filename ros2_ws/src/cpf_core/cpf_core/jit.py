"""``njit``: how this project compiles a kernel with numba (cpf_sim.kernels, the physics';
cpf_core.level_kernel, the level formation's): cache=True keeps the machine code beside the
source (``__pycache__``), so a process after the first loads it instead of compiling it; nogil."""
from numba import njit as _njit

__all__ = ['njit']


def njit(*sig):
    """numba.njit(sig, cache=True, nogil=True) (compiled now with a signature, at its first call
    without); where numba finds nowhere to keep its cache (this directory and ~/.cache both
    read-only) it compiles without one."""
    def deco(fn):
        try:
            return _njit(*sig, cache=True, nogil=True)(fn)
        except RuntimeError as e:        # 'cannot cache function ...: no locator available'
            if 'cannot cache' not in str(e):
                raise
            return _njit(*sig, nogil=True)(fn)
    return deco

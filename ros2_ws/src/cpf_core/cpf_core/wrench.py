"""Wrench allocation for a rigid load on N wires (issue 32, item 3; docs/rigid_load.md, "The
tensions a formation asks for"), pure numpy.

Wire i pulls the load with T_i u_i at its attachment point r_i (u_i the unit vector from the
attachment to the UAV, both in one frame, with the centre of mass at the origin). The wires must
supply the force f and the moment about the centre of mass M that the load's motion asks for,

    sum_i T_i u_i = f,      sum_i T_i (r_i x u_i) = M,      i.e. A T = w, A = [u_i; r_i x u_i] (6 x N),

with f = m_l (a - g e3) and M = J alpha + omega x J omega (0 for a load held level and still).
With more wires than the wrench needs, the tensions are the minimum-norm solution (the even share
between redundant wires, T = A^+ w); where that asks a wire to push, the least-norm tensions of at
least ``min_tension`` (a small quadratic programme). The allocation refuses, naming the key, a
wrench the wires cannot supply (A T = w has no solution: too few wires, or lines that cannot make
the moment) or one that only pushing wires would supply.
"""
from __future__ import annotations

import numpy as np

__all__ = ['WrenchError', 'wrench_matrix', 'allocate', 'RESIDUAL_TOL']

RESIDUAL_TOL = 1e-9         # [-] |A T - w| / max(|w|, 1) above this: the wires cannot supply w


class WrenchError(ValueError):
    """The wires cannot supply the wrench; the message names the key of the setting."""


def wrench_matrix(directions, arms) -> np.ndarray:
    """A (6, N): column i = [u_i; r_i x u_i] for the unit directions u_i (N,3) and the attachment
    points r_i (N,3) [m] from the centre of mass."""
    u = np.asarray(directions, dtype=float)
    r = np.asarray(arms, dtype=float)
    if u.ndim != 2 or u.shape[1] != 3 or r.shape != u.shape:
        raise ValueError(f'directions and arms must both be (N, 3), got {u.shape} and {r.shape}')
    norm = np.linalg.norm(u, axis=1)
    if not np.all(np.abs(norm - 1.0) < 1e-9):
        raise ValueError(f'directions must be unit vectors, got norms {norm.tolist()}')
    return np.vstack([u.T, np.cross(r, u).T])


def allocate(directions, arms, force, moment=(0.0, 0.0, 0.0), min_tension: float = 0.0,
             key: str = 'formation', tol: float = RESIDUAL_TOL) -> np.ndarray:
    """Tensions T (N,) [N] with sum T_i u_i = ``force`` [N] and sum T_i r_i x u_i = ``moment``
    [N m] (all in one frame; ``wrench_matrix``), the minimum-norm solution where the wires are
    redundant. Raises WrenchError naming ``key`` if no tensions supply the wrench (the nearest
    leave more than ``tol`` of it, relative: the message says how much) or if some T_i <
    ``min_tension`` (the wire and its tension). With a ``tol`` above RESIDUAL_TOL the nearest
    (least-squares) tensions are returned when they leave less than that."""
    A = wrench_matrix(directions, arms)
    w = np.concatenate([np.asarray(force, dtype=float).reshape(3), np.asarray(moment, dtype=float).reshape(3)])
    T = np.linalg.pinv(A) @ w
    miss = A @ T - w
    scale = max(float(np.linalg.norm(w)), 1.0)
    if float(np.linalg.norm(miss)) > tol * scale:
        f, m = miss[:3], miss[3:]
        raise WrenchError(f'{key}: the {A.shape[1]} wires cannot carry the load: the nearest tensions leave '
                          f'a force of {np.linalg.norm(f):.3g} N and a moment of {np.linalg.norm(m):.3g} N m '
                          f'about its centre of mass unbalanced (their lines must be able to make the '
                          f'moment the load needs)')
    if T.min() < min_tension:
        T = _least_norm_bounded(A, A @ T, T, min_tension)     # the same wrench (A T of the nearest)
        if T is None:
            low = int(np.argmin(np.linalg.pinv(A) @ w))
            raise WrenchError(f'{key}: no tensions of at least {min_tension:.3g} N carry the load (the '
                              f'minimum-norm ones ask wire {low + 1} to push): the wires cannot carry it this way')
    return T


def _least_norm_bounded(A, w, T0, t_min):
    """The least-norm T with A T = w and T >= t_min (a small quadratic programme: scipy's SLSQP from
    T0 clipped), or None if there is none (within RESIDUAL_TOL). Only when the minimum-norm
    tensions would push: the even share is kept wherever it is feasible."""
    from scipy.optimize import minimize
    n = A.shape[1]
    scale = max(float(np.linalg.norm(w)), 1.0)
    U, sv, _ = np.linalg.svd(A, full_matrices=False)
    Ur = U[:, sv > 1e-12 * sv[0]]                       # A's independent rows (a rank-deficient A: SLSQP needs them)
    Ar, wr = Ur.T @ A, Ur.T @ w
    res = minimize(lambda T: 0.5 * float(T @ T), np.maximum(T0, t_min), jac=lambda T: T, method='SLSQP',
                   bounds=[(t_min, None)] * n, constraints=[{'type': 'eq', 'fun': lambda T: Ar @ T - wr,
                                                            'jac': lambda T: Ar}],
                   options={'ftol': 1e-15, 'maxiter': 500})
    T = np.maximum(res.x, t_min)
    if float(np.linalg.norm(A @ T - w)) > 1e3 * RESIDUAL_TOL * scale:
        return None
    return T

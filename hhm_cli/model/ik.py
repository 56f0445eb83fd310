"""Inverse kinematics of one finger: Levenberg-Marquardt with strict position priority.

This is the slave IK of eq. (14) and the reachability test of eq. (5). The objectives are

    r_p(q) = (p(q) - p*) / L                          (primary: the tip position)
    c_2(q) = w_o |R(q) - R*|_F^2 / 2 + w_r |q - q_ref|^2 / 2   (secondary)

where L is the finger's reach (so position errors are dimensionless), the orientation term is
the Frobenius distance of the tip rotation to its target (exact Jacobian, smooth everywhere)
and the posture term pulls toward a reference configuration (the joint-mapped one), which
makes the solution unique where the finger is redundant for the task.

**Strict priority** (paper footnote 2, ``strict=True``): each iteration takes the damped
Gauss-Newton step for the position, with Sugihara's robust damping (paper ref. [20],
``lambda = |r_p|^2 / 2 + w_n``), and then the secondary objectives' step *in the null space of
the position Jacobian* only, ``dq = dq_p + N z`` with ``N = I - J^T (J J^T)^-1 J``. So the
secondary terms cannot pull the tip off a reachable target, whatever their weights: a
reachable target is met to the solver's precision, and orientation and posture are optimised
over what remains (the redundant directions). A step is kept if the merit
``PRIORITY_WEIGHT |r_p|^2 / 2 + c_2`` does not rise.

**Weighted** (``strict=False``): one damped Newton step on the stacked, weighted residual
``[r_p; sqrt(w_o) vec(R - R*); sqrt(w_r) (q - q_ref)]``, the soft priority: the Gauss-Newton
matrix plus the position residual's exact curvature, falling back to Gauss-Newton where the sum
is not positive definite, with Sugihara's damping capped by the gradient's norm
(``min(|r_p|^2 / 2, |g|)``, after Fan and Yuan) so that it vanishes at every stationary point,
also where the target is out of reach. Why: the mapping's targets are often just out of reach,
where the posture term and the position residual balance; there plain Gauss-Newton with
Sugihara's damping converges only linearly (16 iterations per tracked solve on the seed pair's
motion, to 1e-10 rad), Newton in a few. Why both:
where the target is out of reach, strict priority takes the least-squares point whatever it
costs the posture, and on a planar finger two such points can lie symmetric about the finger
plane (the abduction at one limit or the other, for micrometres of difference), so that the
answer flips between frames; the weighted solve trades a little position for staying near the
joint map. docs/mapping.md has the measurements and the pair file chooses
(``mapping.priority``).

Joint limits are always respected: every iterate is clamped into the box, and a joint at a
bound whose step would push it outward is frozen for that step so the others take over; the
weighted solver re-solves until no joint left free is pushed outward (the re-solved step can
push another: with one pass, that joint was clamped, the cost rose, and at the Shadow thumb's
pinches, two joints at their limits and the target out of reach, the solve did not converge
in 1000 iterations, tests/test_ik_limits.py).

The functions that allocate nothing are compiled without numba's reference counting
(``_nrt=False``): an array view or argument otherwise costs two atomic operations, and those
were 60 % of a mapped frame's time. Working memory comes from the caller, carved into views.

One compiled kernel (numba) does the work for one problem or N: the iteration is a few dozen
small-matrix operations, which cost 1-3 us each in numpy but nanoseconds compiled, and the
online mapper runs up to four solves per frame at control rate. The kernel's forward
kinematics runs on the same axis-aligned step arrays as the batch FK of
:mod:`hhm_cli.model.kinematics`, which is tested against Pinocchio; the tests check the kernel's
pose and Jacobian against Pinocchio too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from hhm_cli.model.kernels import (
    carve1,
    carve2,
    copy1,
    copy2,
    hold_joint,
    pose_jacobian_into,
    spd_solve,
)
from hhm_cli.model.kinematics import FingerChain
from hhm_cli.model.threads import run_chunks, workers
from hhm_cli.model.weights import (  # noqa: F401 (re-exported: the solver's API)
    DEFAULT_ORIENTATION_WEIGHT,
    DEFAULT_POSTURE_WEIGHT,
    IkWeights,
)

PRIORITY_WEIGHT = 1e8
"""Weight of ``|r_p|^2 / 2`` in the strict solver's merit (step acceptance), times the
largest secondary weight when that exceeds 1: a step that moves the tip 1 um further from a
0.1 m-reach target (``|r_p| = 1e-5``) costs 5e-3 times that weight, more than the secondary
terms can gain, so position decides first whatever the weights."""
NULL_SPACE_EPS = 1e-10
"""Regularisation of ``J J^T`` in the null-space projector, relative to its trace: far above
the round-off in forming ``J J^T`` (1e-16 of the trace), so the factorisation never fails;
directions whose singular value is below 1e-5 of the largest count as null (free for the
secondary objectives)."""
DAMPING_FLOOR = 1e-9
"""``w_n`` of the robust damping (dimensionless; position residuals are divided by the reach)."""
PARALLEL_MIN = 256
"""From this many problems on, :func:`solve` spreads them over the cores (threads);
below, a thread start-up costs more than it saves (one stream frame has 1-3)."""
PARALLEL_CHUNK = 64
"""Fewest problems per parallel task."""


@dataclass(frozen=True)
class IkResult:
    """Solutions of N IK problems."""

    q: np.ndarray
    """(N, n) within the joint limits."""
    position_error_m: np.ndarray
    """(N,) |p(q) - p*| (with a box target: the tip's offset from the box)."""
    iterations: np.ndarray
    """(N,) iterations used."""
    converged: np.ndarray
    """(N,) the last step was below the tolerance."""
    cost: np.ndarray
    """(N,) strict: the secondary objective ``c_2`` alone (solutions are compared by position
    first, :func:`pick`); weighted: the whole weighted objective ``|r|^2 / 2``."""


# --------------------------------------------------------------------------------------------
# Compiled kernels
# --------------------------------------------------------------------------------------------


@numba.njit(cache=True, nogil=True)
def _solve_range(k0, k1, chain, goals, outs):
    """Solve problems k0 .. k1 - 1 (see :func:`solve`), with working memory of its own.

    ``chain = (steps, couple, tip_local, tip_rot_local, lo, hi, inv_reach)``, ``goals = (target_p,
    target_r, use_rot, q_ref, use_ref, q_start, w_o, w_r, max_iterations, tolerance,
    box_half, strict)`` and ``outs = (q_out, err_out, it_out, conv_out, cost_out)``: tuples,
    so that each kernel passes them on in one line.
    """
    memory = np.empty(solve_memory_size(goals[5].shape[1], chain[0].shape[0]))
    solve_with(k0, k1, chain, goals, outs, memory)


@numba.njit(cache=True, nogil=True)
def solve_memory_size(n, n_model):
    """Floats of working memory :func:`solve_with` needs for n drivers and n_model joints."""
    rows = 2 * n_model + 7
    size = 9 + 3 + 6 * n + n * n + n + 3 + n + 3 * rows + n * n
    size += n + n * n + n + 3 * n + 3 + n * n  # kept
    size += n * n + n + 3 * n * n + 2 * n  # buffers
    return size + 9 + 9 + 3 + 3 + 3 * n + 4 * n  # buffers3, the strict solver's own


@numba.njit(cache=True, nogil=True, _nrt=False)
def solve_with(k0, k1, chain, goals, outs, memory):
    """:func:`_solve_range` in the caller's ``memory`` (at least :func:`solve_memory_size`).

    Compiled without numba's reference counting (``_nrt=False``): it allocates nothing, and
    the views it carves from ``memory`` would otherwise cost two atomic operations each, which
    were half of a mapped frame's time."""
    steps, couple, tip_local, tip_rot_local, lo, hi, inv_reach = chain
    target_p, target_r, use_rot, q_ref, use_ref, q_start = goals[:6]
    w_o, w_r, max_iterations, tolerance, box_half, strict = goals[6:]
    q_out, err_out, it_out, conv_out, cost_out = outs
    n = q_start.shape[1]
    with_secondary = use_rot or use_ref
    m = n if strict and with_secondary else 0  # the strict solver's extra working memory
    rows = 2 * steps.shape[0] + 7
    at = 0
    rot, at = carve2(memory, at, 3, 3)
    pos, at = carve1(memory, at, 3)
    jac_p, at = carve2(memory, at, 3, n)
    jac_w, at = carve2(memory, at, 3, n)
    hess, at = carve2(memory, at, n, n)
    grad, at = carve1(memory, at, n)
    r_p, at = carve1(memory, at, 3)
    q, at = carve1(memory, at, n)
    scratch, at = carve2(memory, at, rows, 3)
    curvature, at = carve2(memory, at, n, n)
    model_chain = (steps, couple, tip_local, tip_rot_local, inv_reach)
    work = (rot, pos, jac_p, jac_w, r_p, hess, grad, scratch, curvature)
    kept_q, at = carve1(memory, at, n)
    kept_h, at = carve2(memory, at, n, n)  # hessian (weighted) or secondary one (strict)
    kept_g, at = carve1(memory, at, n)  # gradient, likewise
    kept_jac, at = carve2(memory, at, 3, m)  # position Jacobian (strict)
    kept_r, at = carve1(memory, at, 3)  # position residual (strict)
    kept_c, at = carve2(memory, at, n, n)  # position curvature (weighted)
    kept = (kept_q, kept_h, kept_g, kept_jac, kept_r, kept_c)
    chol, at = carve2(memory, at, n, n)  # Cholesky factor (both)
    step, at = carve1(memory, at, n)  # step (both)
    proj, at = carve2(memory, at, m, m)
    h2n, at = carve2(memory, at, m, m)
    rhs, at = carve1(memory, at, m)
    system, at = carve2(memory, at, m, m)
    z, at = carve1(memory, at, m)
    buffers = (chol, step, proj, h2n, rhs, system, z)
    m3, at = carve2(memory, at, 3, 3)
    chol3, at = carve2(memory, at, 3, 3)
    y3, at = carve1(memory, at, 3)
    col3, at = carve1(memory, at, 3)
    x3n, at = carve2(memory, at, 3, m)
    buffers3 = (m3, chol3, y3, col3, x3n)
    free, at = carve1(memory, at, m)  # 1.0: free, 0.0: frozen (strict)
    free_s, at = carve1(memory, at, m)
    dq_p, at = carve1(memory, at, m)
    position_step, at = carve1(memory, at, m)
    strict_work = (free, free_s, dq_p, position_step)
    for k in range(k0, k1):
        kr = k if use_rot else 0  # unused terms come as one dummy row
        kq = k if use_ref else 0
        goal = (target_p[k], target_r[kr], use_rot, q_ref[kq], use_ref, w_o, w_r, box_half)
        for j in range(n):
            q[j] = min(max(q_start[k, j], lo[j]), hi[j])
        if strict and with_secondary:
            iterations, converged, e_p, cost = _iterate_strict(
                model_chain,
                goal,
                lo,
                hi,
                q,
                work,
                kept,
                buffers,
                (*buffers3, *strict_work),
                max_iterations,
                tolerance,
            )
        else:
            iterations, converged, e_p, cost = _iterate_weighted(
                model_chain, goal, lo, hi, q, work, kept, buffers[:2], max_iterations, tolerance
            )
        for j in range(n):
            q_out[k, j] = q[j]
        err_out[k] = np.sqrt(e_p) / inv_reach
        it_out[k] = iterations
        conv_out[k] = converged
        cost_out[k] = cost


@numba.njit(cache=True, nogil=True, _nrt=False)
def _iterate_weighted(model_chain, goal, lo, hi, q, work, kept, memory, max_iterations, tolerance):
    """Soft priority: LM on the stacked weighted residual (the merit is ``|r|^2 / 2``).
    Leaves the answer in ``q``; returns (iterations, converged, |r_p|^2, cost).

    The step is Newton's: the Gauss-Newton matrix plus the position residual's curvature
    (:func:`_position_curvature`), damped, falling back to Gauss-Newton where that sum is not
    positive definite. Why: where the posture term keeps the tip off its target (a target out
    of reach, the mapping's usual case at a pinch), Gauss-Newton converges only linearly, at a
    rate set by the residual against the small posture weight; the tracked mapping solves
    took 16 iterations on average to the 1e-10 rad tolerance."""
    hess, grad, curvature = work[5], work[6], work[8]
    q_kept, kept_hess, kept_grad, kept_curvature = kept[0], kept[1], kept[2], kept[5]
    chol, step = memory
    n = q.shape[0]
    iterations = 0
    converged = False
    extra = 0.0  # Levenberg-Marquardt damping added after a rejected step
    kept_cost = np.inf
    kept_e_p = 0.0
    for _ in range(max_iterations):
        e_p, cost = _model(model_chain, goal, q, work)
        if cost <= kept_cost:
            # accepted (or the start): this is the point to step from
            kept_cost, kept_e_p = cost, e_p
            for i in range(n):
                q_kept[i] = q[i]
                kept_grad[i] = grad[i]
                for j in range(n):
                    kept_hess[i, j] = hess[i, j]
                    kept_curvature[i, j] = curvature[i, j]
            extra *= 0.1
        else:
            # the last step raised the cost (a clamp at a bound, or a step too long for the
            # linear model): go back and damp harder, so the cost never rises and an
            # active-set change cannot make the iteration cycle
            for i in range(n):
                q[i] = q_kept[i]
            extra = max(10.0 * extra, 1e-6)
        g_norm = 0.0
        for i in range(n):
            g_norm += kept_grad[i] * kept_grad[i]
        damping = min(0.5 * kept_e_p, np.sqrt(g_norm)) + DAMPING_FLOOR + extra
        for i in range(n):
            grad[i] = kept_grad[i]
            for j in range(n):
                hess[i, j] = kept_hess[i, j] + kept_curvature[i, j]
            hess[i, i] += damping
        if not spd_solve(hess, grad, chol, step):  # not convex here: Gauss-Newton
            for i in range(n):
                for j in range(n):
                    hess[i, j] = kept_hess[i, j]
                hess[i, i] += damping
            spd_solve(hess, grad, chol, step)
        for _hold in range(n):  # hold the joints the step pushes outward, until none does
            blocked_any = False
            for j in range(n):
                if (q[j] <= lo[j] and step[j] < 0.0) or (q[j] >= hi[j] and step[j] > 0.0):
                    blocked_any = True
                    hold_joint(hess, grad, j)
            if not blocked_any:
                break
            spd_solve(hess, grad, chol, step)
        moved = 0.0
        for j in range(n):
            new = min(max(q[j] + step[j], lo[j]), hi[j])
            moved = max(moved, abs(new - q[j]))
            q[j] = new
        iterations += 1
        if moved < tolerance:
            converged = True
            break
    # the answer is the best point seen (the last step, when tiny, is not evaluated)
    e_p, cost = _model_once(model_chain, goal, q, work)
    if cost > kept_cost:
        for i in range(n):
            q[i] = q_kept[i]
        e_p, cost = _model_once(model_chain, goal, q, work)
    return iterations, converged, e_p, cost


@numba.njit(cache=True, nogil=True, _nrt=False)
def _iterate_strict(
    model_chain, goal, lo, hi, q, work, kept, buffers, buffers3, max_iterations, tolerance
):
    """Strict priority (module docstring). Each iteration tries the full step (position step
    plus the secondary step in its null space), then the position step alone; the first whose
    merit ``PRIORITY_WEIGHT |r_p|^2 / 2 + c_2`` does not rise is kept. A failed secondary step
    damps the secondary step only, so it can never stall the position. Leaves the answer in
    ``q``; returns (iterations, converged, |r_p|^2, c_2)."""
    jac_p, r_p, hess, grad = work[2], work[4], work[5], work[6]
    q_kept, kept_h2, kept_g2, kept_jac, kept_r = kept[:5]
    step = buffers[1]
    m3, chol3, y3 = buffers3[0], buffers3[1], buffers3[2]
    n = q.shape[0]
    priority = PRIORITY_WEIGHT * max(1.0, goal[5], goal[6])  # relative to the largest weight
    free, free_s, dq_p, position_step = buffers3[5], buffers3[6], buffers3[7], buffers3[8]
    for j in range(n):
        free[j] = 1.0
        free_s[j] = 1.0
    e_p, c2 = _model_parts(model_chain, goal, q, work)
    kept_merit = priority * 0.5 * e_p + c2
    kept_e_p = e_p
    copy1(q_kept, q)
    copy2(kept_h2, hess)
    copy1(kept_g2, grad)
    copy2(kept_jac, jac_p)
    copy1(kept_r, r_p)
    extra_p = 0.0  # Levenberg-Marquardt damping of the position step after a failure
    extra_s = 0.0  # and of the secondary step
    iterations = 0
    converged = False
    for _ in range(max_iterations):
        iterations += 1
        # limits first, then position, then the secondary objectives: a joint the position
        # step pushes out of its range is frozen for the position step; a joint the whole
        # step would push out is left out of the null-space step
        for j in range(n):
            free[j] = True
        damping = 0.5 * kept_e_p + DAMPING_FLOOR + extra_p
        for _attempt in range(2):
            _primary_step(kept_jac, kept_r, free, damping, dq_p, m3, chol3, y3)
            if not _freeze_outward(q_kept, lo, hi, dq_p, free):
                break
        for j in range(n):
            free_s[j] = True  # the null space has its own active set: a joint the position
            # step may not push out can still move inward along the null space
        for _attempt in range(2):
            _secondary_step(
                kept_jac,
                kept_h2,
                kept_g2,
                free_s,
                dq_p,
                DAMPING_FLOOR + extra_s,
                step,
                buffers,
                buffers3,
            )
            if not _freeze_outward(q_kept, lo, hi, step, free_s):
                break
        # the full step is shortened, not clamped, where it would leave the limits: a clamped
        # null-space step would no longer be one; the joint that stops it lands on its bound
        alpha = 1.0
        for j in range(n):
            if step[j] < 0.0 and q_kept[j] + step[j] < lo[j]:
                alpha = min(alpha, (lo[j] - q_kept[j]) / step[j])
            elif step[j] > 0.0 and q_kept[j] + step[j] > hi[j]:
                alpha = min(alpha, (hi[j] - q_kept[j]) / step[j])
        secondary_size = 0.0
        for j in range(n):
            secondary_size = max(secondary_size, abs(step[j] - dq_p[j]))
            step[j] *= alpha
        accepted = False
        done = False
        moved = 0.0
        copy1(position_step, dq_p)
        for candidate in range(2):
            trial = step if candidate == 0 else position_step
            finite = True
            for j in range(n):
                finite = finite and np.isfinite(trial[j])
            if not finite:  # cannot happen for finite inputs; never let a NaN into q
                continue
            for j in range(n):
                q[j] = min(max(q_kept[j] + trial[j], lo[j]), hi[j])
            e_p, c2 = _model_parts(model_chain, goal, q, work)
            if candidate == 0:
                # second-order correction: a step along the null space leaves the tip off the
                # target by the curvature of the solution set; one position step from the
                # trial point puts it back before the merit is judged (without it the merit
                # rejects good steps and the secondary terms crawl: the Maratos effect)
                for j in range(n):
                    free[j] = True
                _primary_step(jac_p, r_p, free, DAMPING_FLOOR, dq_p, m3, chol3, y3)
                for j in range(n):
                    q[j] = min(max(q[j] + dq_p[j], lo[j]), hi[j])
                e_p, c2 = _model_parts(model_chain, goal, q, work)
            moved = 0.0
            for j in range(n):
                moved = max(moved, abs(q[j] - q_kept[j]))
            merit = priority * 0.5 * e_p + c2
            if merit <= kept_merit:
                kept_merit, kept_e_p = merit, e_p
                copy1(q_kept, q)
                copy2(kept_h2, hess)
                copy1(kept_g2, grad)
                copy2(kept_jac, jac_p)
                copy1(kept_r, r_p)
                extra_p *= 0.1
                if candidate == 0:
                    extra_s *= 0.1
                else:
                    extra_s = max(10.0 * extra_s, 1e-6)
                accepted = candidate == 0 or secondary_size < tolerance
                done = moved < tolerance and accepted
                accepted = True
                break
        if not accepted:
            extra_p = max(10.0 * extra_p, 1e-6)
            extra_s = max(10.0 * extra_s, 1e-6)
            if extra_p > 1e12:  # no step helps: a stationary point of the merit
                converged = True
                break
        elif done:  # a step this small, and none of the null space left untaken
            converged = True
            break
    copy1(q, q_kept)
    return iterations, converged, kept_e_p, kept_merit - priority * 0.5 * kept_e_p


@numba.njit(cache=True, nogil=True, _nrt=False)
def _freeze_outward(q, lo, hi, step, free) -> bool:
    """Clear ``free`` for joints at a bound that ``step`` pushes outward; True if any."""
    changed = False
    for j in range(q.shape[0]):
        if free[j] and ((q[j] <= lo[j] and step[j] < 0.0) or (q[j] >= hi[j] and step[j] > 0.0)):
            free[j] = False
            changed = True
    return changed


@numba.njit(cache=True, nogil=True, _nrt=False)
def _gram(jac, free, out):
    """``out = J S J^T`` (3x3) over the free joints."""
    for a in range(3):
        for b in range(3):
            acc = 0.0
            for j in range(jac.shape[1]):
                if free[j]:
                    acc += jac[a, j] * jac[b, j]
            out[a, b] = acc


@numba.njit(cache=True, nogil=True, _nrt=False)
def _primary_step(jac, r_p, free, damping, dq_p, m3, chol3, y3):
    """``dq_p = -S J^T (J S J^T + lambda I)^-1 r_p``: the damped least-squares position step
    over the free joints."""
    _gram(jac, free, m3)
    for a in range(3):
        m3[a, a] += damping
    spd_solve(m3, r_p, chol3, y3)  # y3 = -(J S J^T + lambda)^-1 r_p
    for j in range(dq_p.shape[0]):
        acc = 0.0
        if free[j]:
            for a in range(3):
                acc += jac[a, j] * y3[a]
        dq_p[j] = acc


@numba.njit(cache=True, nogil=True, _nrt=False)
def _secondary_step(jac, h2, g2, free, dq_p, mu, step, buffers, buffers3):
    """``step = dq_p + N z`` with ``N = S - S J^T (J S J^T + eps)^-1 J S`` the null space of
    the position over the free joints S, and z minimising the secondary model
    ``(dq_p + N z)^T H2 (dq_p + N z) / 2 + g2^T (dq_p + N z) + mu |z|^2 / 2``."""
    chol, _, proj, h2n, rhs, system, z = buffers
    m3, chol3, y3, col3, x3n = buffers3[:5]
    n = step.shape[0]
    _gram(jac, free, m3)
    eps = NULL_SPACE_EPS * max(m3[0, 0] + m3[1, 1] + m3[2, 2], 1e-300)
    for a in range(3):
        m3[a, a] += eps
    for j in range(n):
        if free[j]:
            for a in range(3):
                col3[a] = jac[a, j]
            spd_solve(m3, col3, chol3, y3)  # y3 = -(J S J^T + eps)^-1 J e_j
            for a in range(3):
                x3n[a, j] = -y3[a]
        else:
            for a in range(3):
                x3n[a, j] = 0.0
    for i in range(n):
        for j in range(n):
            acc = 0.0
            if free[i] and free[j]:
                for a in range(3):
                    acc -= jac[a, i] * x3n[a, j]
                if i == j:
                    acc += 1.0
            proj[i, j] = acc
    for i in range(n):  # g2 + H2 dq_p
        acc = g2[i]
        for j in range(n):
            acc += h2[i, j] * dq_p[j]
        rhs[i] = acc
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for m in range(n):
                acc += h2[i, m] * proj[m, j]
            h2n[i, j] = acc  # H2 N
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for m in range(n):
                acc += proj[i, m] * h2n[m, j]
            system[i, j] = acc  # N H2 N
        system[i, i] += mu
    for i in range(n):  # N (g2 + H2 dq_p), h2n's first column as scratch
        acc = 0.0
        for m in range(n):
            acc += proj[i, m] * rhs[m]
        h2n[i, 0] = acc
    for i in range(n):
        rhs[i] = h2n[i, 0]
    spd_solve(system, rhs, chol, z)  # z = -(N H2 N + mu)^-1 N (g2 + H2 dq_p)
    for i in range(n):
        acc = dq_p[i]
        for m in range(n):
            acc += proj[i, m] * z[m]
        step[i] = acc


@numba.njit(cache=True, nogil=True)
def _solve_kernel(chain, goals, outs):
    """All problems on this thread (one frame of a stream: no thread start-up)."""
    n_prob = goals[5].shape[0]
    _solve_range(n_prob - n_prob, n_prob, chain, goals, outs)  # a literal 0: another compile


# inline="always" on the weighted model and its two parts, and on nothing larger: inlined,
# the weighted path runs as fast as before the strict solver arrived (interleaved runs,
# map_batch one thread: parity within the noise); inlining the iterations too cost 45 s more
# of first-run compilation for no measurable gain.
@numba.njit(cache=True, nogil=True, inline="always", _nrt=False)
def _model(chain, goal, q, work):
    """Residuals at q for the weighted solver: fills the Gauss-Newton ``hess`` and ``grad``
    (undamped) of every term and returns ``(|r_p|^2, cost)`` with ``cost = |r|^2 / 2``."""
    rot, jac_w, hess, grad = work[0], work[3], work[5], work[6]
    e_p = _position_terms(chain, goal, q, work)
    _position_curvature(chain, work)
    cost = 0.5 * e_p + _secondary_terms(goal, q, rot, jac_w, hess, grad)
    return e_p, cost


@numba.njit(cache=True, nogil=True, inline="always", _nrt=False)
def _position_curvature(chain, work):
    """``sum_a r_a d2 r_a / dq dq`` into ``work[8]``: the part of the position term's Hessian
    that Gauss-Newton leaves out, with respect to the drivers.

    For revolute joints ``d2 p / dθ_i dθ_j = w_i x (w_j x (p - o_j))`` for i <= j (joint i
    turns joint j's axis, origin and the tip alike; the Jacobi identity collects the terms),
    and a coupling ``θ_i = m_i q[s_i] + c_i`` scales it by ``m_i m_j`` into entry
    ``(s_i, s_j)``. Tested against central differences of the gradient."""
    steps, couple, inv_reach = chain[0], chain[1], chain[4]
    pos, r_p, scratch, curvature = work[1], work[4], work[7], work[8]
    n_model = steps.shape[0]
    m = curvature.shape[0]
    for a in range(m):
        for b in range(m):
            curvature[a, b] = 0.0
    r0, r1, r2 = r_p[0] * inv_reach, r_p[1] * inv_reach, r_p[2] * inv_reach
    for j in range(n_model):
        d0 = pos[0] - scratch[j, 0]
        d1 = pos[1] - scratch[j, 1]
        d2 = pos[2] - scratch[j, 2]
        w0, w1, w2 = scratch[n_model + j, 0], scratch[n_model + j, 1], scratch[n_model + j, 2]
        v0 = w1 * d2 - w2 * d1
        v1 = w2 * d0 - w0 * d2
        v2 = w0 * d1 - w1 * d0
        b = int(couple[j, 0])
        for i in range(j + 1):
            u0, u1 = scratch[n_model + i, 0], scratch[n_model + i, 1]
            u2 = scratch[n_model + i, 2]
            t = r0 * (u1 * v2 - u2 * v1) + r1 * (u2 * v0 - u0 * v2) + r2 * (u0 * v1 - u1 * v0)
            t *= couple[i, 1] * couple[j, 1]
            a = int(couple[i, 0])
            curvature[a, b] += t
            if i != j:
                curvature[b, a] += t


@numba.njit(cache=True, nogil=True, _nrt=False)
def _model_once(chain, goal, q, work):
    """:func:`_model` as a call, for the evaluations after the loop: inlined there too, the
    model's code was compiled three times over for nothing measurable."""
    return _model(chain, goal, q, work)


@numba.njit(cache=True, nogil=True, _nrt=False)
def _model_parts(chain, goal, q, work):
    """Residuals at q for the strict solver: ``jac_p`` and ``r_p`` of the position, and in
    ``hess`` and ``grad`` the secondary terms alone; returns ``(|r_p|^2, c_2)``."""
    rot, jac_w, hess, grad = work[0], work[3], work[5], work[6]
    e_p = _position_terms(chain, goal, q, work)
    n = q.shape[0]
    for i in range(n):
        grad[i] = 0.0
        for j in range(n):
            hess[i, j] = 0.0
    return e_p, _secondary_terms(goal, q, rot, jac_w, hess, grad)


@numba.njit(cache=True, nogil=True, inline="always", _nrt=False)
def _position_terms(chain, goal, q, work):
    """Pose, Jacobians, the scaled position residual ``r_p`` and Jacobian (in ``work``), and
    ``hess = J_p^T J_p``, ``grad = J_p^T r_p``; returns ``|r_p|^2``."""
    steps, couple, tip_local, tip_rot_local, inv_reach = chain
    target_p, box_half = goal[0], goal[7]
    rot, pos, jac_p, jac_w, r_p, hess, grad, scratch = work[:8]
    n = q.shape[0]
    pose_jacobian_into(steps, couple, tip_local, tip_rot_local, q, rot, pos, jac_p, jac_w, scratch)
    for a in range(3):
        off = pos[a] - target_p[a]
        keep = 1.0
        if box_half > 0.0:
            if abs(off) > box_half:
                off = off - box_half if off > 0 else off + box_half
            else:
                off = 0.0
                keep = 0.0
        r_p[a] = off * inv_reach
        for j in range(n):
            jac_p[a, j] *= inv_reach * keep
    e_p = 0.0
    for a in range(3):
        e_p += r_p[a] * r_p[a]
    for i in range(n):
        g = 0.0
        for a in range(3):
            g += jac_p[a, i] * r_p[a]
        grad[i] = g
        for j in range(n):
            h = 0.0
            for a in range(3):
                h += jac_p[a, i] * jac_p[a, j]
            hess[i, j] = h
    return e_p


@numba.njit(cache=True, nogil=True, inline="always", _nrt=False)
def _secondary_terms(goal, q, rot, jac_w, hess, grad):
    """Add the orientation and posture terms' Gauss-Newton parts to ``hess`` and ``grad``;
    returns their cost ``c_2``."""
    target_r, use_rot, q_ref, use_ref, w_o, w_r = (
        goal[1],
        goal[2],
        goal[3],
        goal[4],
        goal[5],
        goal[6],
    )
    n = q.shape[0]
    cost = 0.0
    if use_rot:
        # d vec(R)/dq_j = vec(S(w_j) R). In closed form, with N = R* R^T:
        #   <S(w_i) R, S(w_j) R>_F = 2 w_i . w_j
        #   <S(w_i) R, R - R*>_F = w_i . u,  u = (N_12 - N_21, N_20 - N_02, N_01 - N_10)
        acc = 0.0
        for a in range(3):
            for b in range(3):
                d = rot[a, b] - target_r[a, b]
                acc += d * d
        cost += 0.5 * w_o * acc
        u0 = u1 = u2 = 0.0
        for c in range(3):  # N_ab = sum_c R*_ac R_bc
            u0 += target_r[1, c] * rot[2, c] - target_r[2, c] * rot[1, c]
            u1 += target_r[2, c] * rot[0, c] - target_r[0, c] * rot[2, c]
            u2 += target_r[0, c] * rot[1, c] - target_r[1, c] * rot[0, c]
        for i in range(n):
            wi0, wi1, wi2 = jac_w[0, i], jac_w[1, i], jac_w[2, i]
            grad[i] += w_o * (wi0 * u0 + wi1 * u1 + wi2 * u2)
            for j in range(n):
                hess[i, j] += (
                    2.0 * w_o * (wi0 * jac_w[0, j] + wi1 * jac_w[1, j] + wi2 * jac_w[2, j])
                )
    if use_ref:
        acc = 0.0
        for i in range(n):
            d = q[i] - q_ref[i]
            acc += d * d
            hess[i, i] += w_r
            grad[i] += w_r * d
        cost += 0.5 * w_r * acc
    return cost


SELECT_TOL_M = 1e-4
"""Solutions whose tip errors are within this of the best are equal in position, and their
secondary objective decides (the posture toward the joint map): so the branch the mapping
follows does not flip between frames where two branches miss an unreachable target by nearly
the same distance."""


@numba.njit(cache=True, nogil=True, _nrt=False)
def pick(err_m, cost, strict):
    """Index of the best of several solutions of one problem: strict, the lowest ``cost``
    among those within :data:`SELECT_TOL_M` of the smallest tip error (ties: the first);
    weighted, the lowest ``cost``."""
    best = 0
    if strict:
        lowest = err_m[0]
        for s in range(1, err_m.shape[0]):
            lowest = min(lowest, err_m[s])
        best = -1
        for s in range(err_m.shape[0]):
            if err_m[s] <= lowest + SELECT_TOL_M and (best < 0 or cost[s] < cost[best]):
                best = s
        return best
    for s in range(1, cost.shape[0]):
        if cost[s] < cost[best]:
            best = s
    return best


def pick_rows(err_m: np.ndarray, cost: np.ndarray, strict: bool) -> np.ndarray:
    """:func:`pick` for many problems at once: (S, N) errors and costs of S solutions of N
    problems -> (N,) the index of each problem's best (vectorised: the batch path's
    multi-start has one choice per frame)."""
    if not strict:
        return np.argmin(cost, axis=0)
    near = err_m <= err_m.min(axis=0) + SELECT_TOL_M
    return np.argmin(np.where(near, cost, np.inf), axis=0)


def _arrays(chain: FingerChain) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return chain.kernel_arrays[:3]


def chain_arrays(chain: FingerChain) -> tuple:
    """The ``chain`` tuple of the compiled solver: step arrays, coupling, limits, 1 / reach."""
    steps, tip_local, tip_rot, lo, hi = chain.kernel_arrays
    # writeable copies: the chain's limits are read-only arrays, and numba compiles another
    # copy of the whole solver for read-only arguments (the mapping's packed limits are not)
    lo, hi = np.array(lo), np.array(hi)
    return (steps, chain.kernel_coupling, tip_local, tip_rot, lo, hi, 1.0 / chain.reach_m())


def scratch_rows(chain: FingerChain) -> int:
    """Rows of :func:`pose_jacobian_into`'s working memory for this chain."""
    return 2 * chain.n_model_joints + 7


def as_rows(a, rows: int, cols: int) -> np.ndarray:
    """``a`` as the C-contiguous float64 (rows, cols) array the kernels take, copied only when
    it is not one already (the common case costs nothing: this runs several times per
    stream frame)."""
    if (
        isinstance(a, np.ndarray)
        and a.shape == (rows, cols)
        and a.dtype == np.float64
        and a.flags.c_contiguous
    ):
        return a
    return np.ascontiguousarray(np.reshape(np.asarray(a, dtype=float), (rows, cols)))


def pose_jacobian(chain: FingerChain, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kernel's tip rotation, position and (6, n) Jacobian for one configuration (for
    testing it against Pinocchio)."""
    steps, tip_local, tip_rot = _arrays(chain)
    n = chain.n_joints
    rot, pos = np.empty((3, 3)), np.empty(3)
    jac_p, jac_w = np.empty((3, n)), np.empty((3, n))
    q = np.asarray(q, dtype=float)
    scratch = np.empty((scratch_rows(chain), 3))
    pose_jacobian_into(
        steps, chain.kernel_coupling, tip_local, tip_rot, q, rot, pos, jac_p, jac_w, scratch
    )
    return rot, pos, np.vstack([jac_p, jac_w])


DEFAULT_WEIGHTS = IkWeights()
_EMPTY_R = np.zeros((1, 3, 3))
_EMPTY_Q = np.zeros((1, 1))


def solve(
    chain: FingerChain,
    target_position_m: np.ndarray,
    q_start: np.ndarray,
    target_rotation: np.ndarray | None = None,
    q_reference: np.ndarray | None = None,
    weights: IkWeights = DEFAULT_WEIGHTS,
    max_iterations: int = 60,
    tolerance_rad: float = 1e-10,
    box_half_m: float | None = None,
) -> IkResult:
    """Solve N IK problems of one finger.

    Args:
        chain: The finger.
        target_position_m: (N, 3) tip position targets, hand frame ((3,) for one problem).
        q_start: (N, n) initial configurations, clamped into the limits first ((n,) for one).
        target_rotation: (N, 3, 3) tip orientation targets, or None for position only.
        q_reference: (N, n) posture reference, or None for no posture term.
        weights: Secondary objective weights.
        max_iterations: Iteration cap per problem.
        tolerance_rad: A problem stops when its largest joint step is below this.
        box_half_m: If given, the position target is the axis-aligned cube of this half side
            around ``target_position_m`` (residual: the tip's offset from the cube), as the
            reachability test of eq. (5) needs; ``position_error_m`` is then that offset.

    Returns:
        The solutions; never raises for an unreachable target (the error is reported).
    """
    n = chain.n_joints
    q0 = np.asarray(q_start, dtype=float)
    n_prob = q0.size // n
    q0 = as_rows(q0, n_prob, n)
    target_p = as_rows(target_position_m, n_prob, 3)
    use_rot = target_rotation is not None and weights.orientation > 0.0
    use_ref = q_reference is not None and weights.posture > 0.0
    target_r = (
        np.ascontiguousarray(np.reshape(target_rotation, (n_prob, 3, 3)), dtype=float)
        if use_rot
        else _EMPTY_R
    )
    q_ref = (
        np.ascontiguousarray(np.reshape(q_reference, (n_prob, n)), dtype=float)
        if use_ref
        else _EMPTY_Q
    )
    q_out = np.empty((n_prob, n))
    err = np.empty(n_prob)
    its = np.empty(n_prob, dtype=np.int64)
    conv = np.empty(n_prob, dtype=np.bool_)
    cost = np.empty(n_prob)
    box = float(box_half_m) if box_half_m is not None else 0.0
    tail = (float(weights.orientation), float(weights.posture), int(max_iterations))
    tail += (float(tolerance_rad), box, bool(weights.strict))
    arrays = chain_arrays(chain)

    def run(k0: int, k1: int) -> None:
        rot = target_r[k0:k1] if use_rot else target_r
        ref = q_ref[k0:k1] if use_ref else q_ref
        goals = (target_p[k0:k1], rot, use_rot, ref, use_ref, q0[k0:k1], *tail)
        outs = (q_out[k0:k1], err[k0:k1], its[k0:k1], conv[k0:k1], cost[k0:k1])
        _solve_kernel(arrays, goals, outs)

    # from PARALLEL_MIN problems on, chunks on all cores (below, a thread costs more than it
    # saves; one stream frame has 1-3); problems are independent, so chunks change nothing
    chunk = n_prob if n_prob < PARALLEL_MIN else max(PARALLEL_CHUNK, -(-n_prob // (4 * workers())))
    run_chunks(run, n_prob, max(chunk, 1))
    return IkResult(q=q_out, position_error_m=err, iterations=its, converged=conv, cost=cost)

"""Damped-least-squares inverse kinematics of the WAM for a named site.

For a site position ``x(q)`` and frame ``R(q)`` the task error is ``e = [x* - x ; w_o e_o]``, with
``e_o`` the rotation error (``z x u*`` for an approach direction ``u*`` on the site's z axis, plus
the frame error ``1/2 sum_k r_k x r*_k`` when a roll reference fixes the site's x axis too). The
step is the damped least-squares solution (Wampler; Nakamura & Hanafusa)

    dq = J^T (J J^T + lambda^2 I)^{-1} e + (I - J^+ J) k_0 (q_rest - q),

with ``J`` from :func:`mujoco.mj_jacSite` (rotation rows projected orthogonally to ``z`` when only
the approach is constrained), the step clamped in size and the joints clamped to their limits after
every step. A few deterministic restarts (the current configuration, the home posture, seeded random
configurations) are tried before a target is declared unreachable; the result says why.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["IKResult", "solve_ik"]


@dataclass(frozen=True)
class IKResult:
    """Outcome of :func:`solve_ik`.

    Attributes:
        success: position error <= ``pos_tol`` and orientation error <= ``ori_tol``.
        q: the best joint configuration found (7,), always within the joint limits.
        position_error: site-to-target distance (m) at ``q``.
        orientation_error: angle (rad) between the site z axis and the approach direction (and, with
            a roll reference, the full frame error angle); 0 when no orientation was asked for.
        iterations: iterations used by the successful (or last) attempt.
        message: a human-readable reason, naming the residual and the joints at their limits when
        the
            target is unreachable.
    """

    success: bool
    q: np.ndarray
    position_error: float
    orientation_error: float
    iterations: int
    message: str


def _unit(v: np.ndarray | None, name: str) -> np.ndarray | None:
    if v is None:
        return None
    a = np.asarray(v, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite 3-vector, got {v!r}")
    n = np.linalg.norm(a)
    if n < 1e-9:
        raise ValueError(f"{name} must be non-zero, got {v!r}")
    return a / n


def _attempt(scene, sid, target, u, xref, q0, q_rest, max_iters, pos_tol, ori_tol, damping):
    m, d = scene.model, scene.kin_data
    adr, dof = scene.arm_qpos_adr, scene.arm_dof_adr
    lo, hi = scene.joint_range[:, 0], scene.joint_range[:, 1]
    jacp = np.zeros((3, m.nv))
    jacr = np.zeros((3, m.nv))
    q = np.clip(q0, lo, hi)
    pos_err = ori_err = np.inf
    w_ori = 0.3  # metres per radian: weights 1 rad of orientation like 0.3 m of position
    best_score, best_it = np.inf, 0
    it = 0
    for it in range(1, max_iters + 1):
        d.qpos[adr] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        x = d.site_xpos[sid]
        r = d.site_xmat[sid].reshape(3, 3)
        ep = target - x
        pos_err = float(np.linalg.norm(ep))
        rows = [ep]
        mujoco.mj_jacSite(m, d, jacp, jacr, sid)
        jac = [jacp[:, dof]]
        if u is not None:
            z = r[:, 2]
            if xref is None:
                eo = np.cross(z, u)
                ori_err = float(np.arctan2(np.linalg.norm(eo), np.dot(z, u)))
                proj = np.eye(3) - np.outer(z, z)
                jac.append(w_ori * proj @ jacr[:, dof])
            else:
                rt = np.column_stack([xref, np.cross(u, xref), u])
                eo = 0.5 * sum(np.cross(r[:, k], rt[:, k]) for k in range(3))
                cos = np.clip((np.trace(rt @ r.T) - 1.0) / 2.0, -1.0, 1.0)
                ori_err = float(np.arccos(cos))
                jac.append(w_ori * jacr[:, dof])
            rows.append(w_ori * eo)
        else:
            ori_err = 0.0
        if pos_err <= pos_tol and ori_err <= ori_tol:
            return True, q, pos_err, ori_err, it
        score = pos_err + w_ori * ori_err
        if score < 0.99 * best_score:
            best_score, best_it = score, it
        elif it - best_it > 20:  # stalled (local minimum or joint limits): give up this start
            break
        e = np.concatenate(rows)
        j = np.vstack(jac)
        step = float(np.linalg.norm(e))
        if step > 0.05:
            e = e * (0.05 / step)
        # damping and the null-space pull fade out near the target: no steady-state bias
        lam2 = damping**2 * min(1.0, step / 0.01)
        x = np.linalg.solve(j @ j.T + lam2 * np.eye(j.shape[0]), j)  # (J J^T + l^2 I)^-1 J
        dq = x.T @ e
        k0 = 0.05 * min(1.0, step / 0.01)
        dq += k0 * ((q_rest - q) - x.T @ (j @ (q_rest - q)))
        q = np.clip(q + dq, lo, hi)
    return False, q, pos_err, ori_err, it


def solve_ik(
    scene,
    site: str,
    target_pos: np.ndarray,
    approach_dir: np.ndarray | None = None,
    *,
    roll_dir: np.ndarray | None = None,
    q0: np.ndarray | None = None,
    q_rest: np.ndarray | None = None,
    pos_tol: float = 2e-4,
    ori_tol: float = 2e-3,
    max_iters: int = 150,
    damping: float = 0.02,
    restarts: int = 4,
    seed: int = 0,
) -> IKResult:
    """Joint angles that bring ``site`` to ``target_pos`` with its z axis along ``approach_dir``.

    Args:
        scene: a :class:`~tactile_envs.sim.scene.Scene` (its ``kin_data`` is used; ``data`` is not
            touched).
        site: site alias (``"fingertip"``, ``"palm_centre"``, ``"flange"``) or full site name.
        target_pos: world target (3,), metres.
        approach_dir: desired direction of the site's z axis (the fingertip's approach axis), or
        None.
        roll_dir: desired direction of the site's x axis (projected orthogonally to
            ``approach_dir``); the IK falls back to the approach alone if the full frame is
            unreachable.
        q0: starting configuration (default: the current arm configuration of ``scene.data``).
        q_rest: posture the null-space term pulls towards (default: :data:`~tactile_envs.sim.scene.
            HOME_ARM_Q`).
        pos_tol, ori_tol: success tolerances (m, rad).
        max_iters, damping, restarts, seed: iteration limit per attempt, DLS damping, number of
            random restarts after the deterministic starts, and their seed.
    """
    from tactile_envs.sim.scene import HOME_ARM_Q

    sid = scene.site_id(site)
    target = np.asarray(target_pos, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ValueError(f"target_pos must be a finite 3-vector, got {target_pos!r}")
    u = _unit(approach_dir, "approach_dir")
    xref = _unit(roll_dir, "roll_dir")
    if xref is not None:
        if u is None:
            raise ValueError("roll_dir needs approach_dir")
        xref = xref - np.dot(xref, u) * u
        n = np.linalg.norm(xref)
        xref = None if n < 1e-6 else xref / n
    for name, val in (("pos_tol", pos_tol), ("ori_tol", ori_tol), ("damping", damping)):
        if not val > 0:
            raise ValueError(f"{name} must be > 0, got {val}")
    if int(max_iters) < 1 or int(restarts) < 0:
        raise ValueError(f"max_iters must be >= 1 and restarts >= 0, got {max_iters}, {restarts}")
    lo, hi = scene.joint_range[:, 0], scene.joint_range[:, 1]
    rest = HOME_ARM_Q if q_rest is None else np.asarray(q_rest, dtype=float)
    starts = [scene.arm_q if q0 is None else np.asarray(q0, dtype=float), HOME_ARM_Q]
    rng = np.random.default_rng(seed)
    starts += [rng.uniform(lo * 0.8, hi * 0.8) for _ in range(int(restarts))]
    best = None
    for refs in [xref] if xref is None else [xref, None]:
        for start in starts:
            if start.shape != (7,):
                raise ValueError(f"q0 must have shape (7,), got {start.shape}")
            ok, q, pe, oe, it = _attempt(
                scene, sid, target, u, refs, start, rest, int(max_iters), pos_tol, ori_tol, damping
            )
            score = pe + 0.1 * oe
            if best is None or score < best[0]:
                best = (score, q, pe, oe, it)
            if ok:
                return IKResult(True, q.copy(), pe, oe, it, "converged")
    _, q, pe, oe, it = best
    at_limit = [f"J{i + 1}" for i in range(7) if min(q[i] - lo[i], hi[i] - q[i]) < 1e-3]
    msg = (
        f"target {np.round(target, 4).tolist()} unreachable for site {site!r}: best residual "
        f"position error {pe * 1000:.1f} mm, orientation error {np.degrees(oe):.1f} deg after "
        f"{len(starts)} starts"
        + (f"; joints at their limits: {', '.join(at_limit)}" if at_limit else "")
    )
    return IKResult(False, q.copy(), pe, oe, it, msg)

"""The compiled policy as a rich tree, for ``tskill show``."""

from __future__ import annotations

import numpy as np
from rich.tree import Tree

from tactile_dsl.compiled import CompiledPrimitive, CompiledSkill, FloatArray
from tactile_dsl.language.describe import describe_transition


def _v(a: FloatArray, scale: float = 1.0) -> str:
    return "[" + ", ".join(f"{x * scale + 0.0:.4g}" for x in a) + "]"  # + 0.0: no "-0"


def _motion(p: CompiledPrimitive) -> str:
    m = p.motion
    parts: list[str] = []
    if m.mode == "goal":
        if m.position is not None:
            parts.append(f"to {_v(m.position)} m")
        if m.orientation is not None:
            parts.append(f"orientation {_v(m.orientation)}")
        where = "goal in task frame"
    else:
        if m.position is not None and np.any(m.position != 0):
            parts.append(f"translate {_v(m.position)} m")
        if m.rotation is not None:
            angle = float(np.linalg.norm(m.rotation))
            axis = m.rotation / angle if angle > 0 else m.rotation
            parts.append(f"rotate {angle:.4g} rad about {_v(axis)}")
        where = f"offset from x0 in {m.frame} frame"
    d = m.dmp
    learned = "learned weights" if d.weights_position is not None else "minimum-jerk shape"
    a = p.approach
    guard = (
        ""
        if a is None
        else f"; guarded approach: ≤ {a.speed * 1e3:g} mm/s over the last {a.distance * 1e3:g} mm"
    )
    return (
        f"motion: DMP {where}: {', '.join(parts) or 'hold'}; λ = {m.duration:g} s, "
        f"N = {d.n_basis}, α_z = {d.alpha_z:g}, β_z = {d.beta_z:g}, α_s = {d.alpha_s:g}, "
        f"{d.integration}, {learned}{guard}"
    )


def _force(p: CompiledPrimitive) -> str:
    f = p.force
    if f.mode == "none":
        return "force: none (impedance only)"
    if f.mode == "wrench":
        return f"force: f_d = {_v(f.wrench[:3])} N, {_v(f.wrench[3:])} Nm in {f.frame} frame"
    return (
        f"force: f_d = Ω (x_zf − x_d) (eq. 8), Ω = {_v(f.stiffness)} N/m, "
        f"x_zf = {_v(f.zero_force_position)} m"
    )


def _gains(p: CompiledPrimitive) -> str:
    g = p.gains
    damping = (
        f"ζ = {g.damping_ratio:g}"
        if g.damping_ratio is not None
        else f"D = {_v(g.damping)}"
        if g.damping is not None
        else "?"
    )
    return (
        f"gains: K = {_v(g.stiffness[:3])} N/m, {_v(g.stiffness[3:])} Nm/rad, {damping}, "
        f"null space {g.nullspace_stiffness:g} Nm/rad; force PID k_p = {g.kp:g}, "
        f"k_i = {g.ki:g} 1/s, k_d = {g.kd:g} s (|I| ≤ {g.integral_limit:g} N); "
        f"δ_frc = {g.delta_frc:g} m"
    )


def policy_tree(policy: CompiledSkill) -> Tree:
    root = Tree(f"[bold]{policy.name}[/bold] {policy.version}  ({policy.source_path})")
    if policy.description:
        root.add(policy.description)
    t = policy.tool
    root.add(f"robot: {policy.robot}; tool: {t.name}, tip {_v(t.tip_position)} m, {t.mass:g} kg")
    frame = f"task frame: {policy.task_frame}"
    if policy.task_frame_description:
        frame += f" — {policy.task_frame_description}"
    root.add(frame)
    theta = root.add("θ (parameter server)")
    for name, value in policy.params.items():
        shown = (
            f"{value:g}"
            if isinstance(value, float)
            else "[" + ", ".join(f"{x:g}" for x in value) + "]"
        )
        mark = "  [yellow](set on the command line)[/yellow]" if name in policy.overrides else ""
        theta.add(f"{name} = {shown}{mark}")
    prims = root.add("primitives")
    r = policy.repeat
    for p in policy.primitives:
        block = ""
        if r is not None and r.first <= p.index <= r.last:
            block = "  [dim](repeated block)[/dim]"
        node = prims.add(f"[bold]{p.id}[/bold]: {p.kind.symbol} {p.kind.value}{block}")
        if p.description:
            node.add(p.description)
        node.add(_motion(p))
        node.add(_force(p))
        node.add(_gains(p))
        tr = node.add("transitions (checked in order)")
        for transition in p.transitions:
            tr.add(describe_transition(transition, policy.primitives))
    if r is not None:
        root.add(
            f"repeat: {policy.primitives[r.first].id} … {policy.primitives[r.last].id} "
            + (
                f"until success, at most {r.max_count} times"
                + (f", then {r.after_success} times more" if r.after_success else "")
                if policy.success is not None
                else f"{r.max_count} times (no success criterion)"
            )
        )
    lim = policy.limits
    root.add(
        f"limits: contact force < {lim.max_contact_force:g} N (reflex {lim.reflex_force:g} N), "
        f"tool speed ≤ {lim.max_tool_speed:g} m/s, ≤ {lim.max_tool_angular_speed:g} rad/s, "
        f"workspace {_v(lim.workspace_min)} … {_v(lim.workspace_max)} m, "
        f"timeout {lim.timeout:g} s"
    )
    root.add(
        "success: the primitives complete (no criterion)"
        if policy.success is None
        else f"success (sensed): {policy.success.describe()}"
    )
    if policy.scene is not None:
        settings = ", ".join(f"{k} = {v:g}" for k, v in policy.scene_settings.items())
        root.add(f"simulation: scene {policy.scene}" + (f" ({settings})" if settings else ""))
        c = policy.check
        if c is not None:
            root.add(f"ground-truth check: {c.metric} ≥ {c.at_least:g} {c.unit}")
    return root

"""Steppable solvers built from a scenario: set up once, then advanced one output step at a time
(what the ROS nodes wrap), plus whole-run calls that take the fast paths (batch studies).

Time: output step k is at t_k = k * output_dt; the dynamic solvers take ``output_every`` internal
steps of ``time_step`` between output steps. Loads move linearly in time within an output step.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import Scenario
from .rail import RailModel, RailSection, RailSupports
from .fem import point_load_matrix
from .sleeper import SleeperModel
from .system import NewmarkSolver, StaticSolver


# ------------------------------------------------------------------------------ model building
def rail_supports(sc: Scenario, support_model="bearing_area") -> RailSupports:
    """Per-sleeper supports of the rail from the track's sleeper type, pad and ballast.

    Surrogate sleeper support per rail seat: ``bearing_area``: k = ∫ C b dy / 2 (rigid sleeper);
    ``sleeper_flexibility``: k = 1 / w_seat of the sleeper beam under a unit load on both rail
    seats (includes the sleeper's bending)."""
    t = sc.track
    spec = sc.sleeper_types[t["sleeper_type"]]
    ns = t["n_sleepers"]
    y = np.linspace(0, spec.length, 4001)
    b = spec.width_bottom(y)
    k_half = np.trapezoid(spec.bed_modulus(y) * b, y) / 2
    c_half = np.trapezoid(spec.bed_damping(y) * b, y) / 2
    if support_model == "sleeper_flexibility":
        m = SleeperModel(spec, 0.01, "point")
        u = StaticSolver(m.system).solve(m.system.load(h=[1.0, 1.0]))[:, 0]
        ws = np.interp(spec.rail_seats, m.y, m.deflection(u))
        k_half = 1.0 / ws.mean()
    one = np.ones(ns)
    sup = RailSupports(y=sc.sleeper_positions, k_pad=sc.pad["stiffness"] * one,
                       c_pad=sc.pad["damping"] * one, k_ballast=k_half * one, c_ballast=c_half * one,
                       mass=spec.mass() / 2 * one, gap=np.zeros(ns),
                       width=float(np.interp(spec.rail_seats[0], y, b)) * one)
    for o in t["overrides"]:
        j = o["sleeper"]
        if o.get("gap") is not None:
            sup.gap[j] = o["gap"]
        if o.get("support_scale") is not None:
            sup.k_ballast[j] *= o["support_scale"]
            sup.c_ballast[j] *= o["support_scale"]
        if o.get("pad_scale") is not None:
            sup.k_pad[j] *= o["pad_scale"]
            sup.c_pad[j] *= o["pad_scale"]
    return sup


def rail_model(sc: Scenario) -> RailModel:
    rs = sc.rail_solver
    return RailModel(RailSection(sc.rail.EI, sc.rail.mass_per_length), rail_supports(sc),
                     sc.track["rail_length"], rs["element_length"], rs["foundation"], rs["distribution"])


def sleeper_model(sc: Scenario, type_name) -> SleeperModel:
    ss = sc.sleeper_solver
    return SleeperModel(sc.sleeper_types[type_name], ss["element_length"], ss["load_model"],
                        ss["tensionless"])


@dataclass
class State:
    """Solver state at one output step: arrays (n,) or (n, m); ``active`` the contact flags."""
    t: float
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray
    active: np.ndarray


# ------------------------------------------------------------------------------ rail
class RailStepper:
    """Rail solver for one method. ``reset`` at a load configuration, then ``advance_to`` per
    output step with the wheel positions at the end of the step (m), the speed (m/s) and the wheel
    loads (N). Static: equilibrium at those positions. Dynamic: Newmark over the step."""

    def __init__(self, model: RailModel, method, time_step, output_every):
        if method not in ("static", "dynamic"):
            raise ValueError(f"method must be static or dynamic, got {method!r}")
        self.model, self.method = model, method
        self.dt, self.every = float(time_step), int(output_every)
        self.static = StaticSolver(model.system)
        self.newmark = NewmarkSolver(model.system, self.dt) if method == "dynamic" else None
        self.t = 0.0

    def reset(self, t, wheel_y, wheel_Q) -> State:
        """Start (or restart, e.g. after a module swap) in static equilibrium at time t."""
        self.t = float(t)
        if self.newmark is not None:
            self.newmark.start_static(t, wheel_y=wheel_y, wheel_Q=wheel_Q)
            return self._nm_state()
        return self._static_state(wheel_y, wheel_Q)

    def advance_to(self, t, wheel_y, speed, wheel_Q) -> State:
        """Advance one output step to time t (s), where the wheels are at ``wheel_y`` (m); they
        moved at ``speed`` (m/s) since the previous output step."""
        self.t = float(t)
        if self.newmark is None:
            return self._static_state(wheel_y, wheel_Q)
        y0 = np.asarray(wheel_y, float) - speed * self.t
        self.newmark.advance(self.every, wheel_y0=y0, wheel_speed=speed, wheel_Q=wheel_Q)
        self.newmark.t = self.t
        return self._nm_state()

    def _static_state(self, wheel_y, wheel_Q):
        f = self.model.system.load(wheel_y=wheel_y, wheel_Q=wheel_Q)[:, 0]
        u = self.static.solve(f)
        z = np.zeros_like(u)
        return State(self.t, u, z, z, self.static.active.copy())

    def _nm_state(self):
        nm = self.newmark
        return State(self.t, nm.u[:, 0].copy(), nm.v[:, 0].copy(), nm.a[:, 0].copy(), nm.active.copy())


def rail_outputs(model: RailModel, u, v, a, active, wheel_y, wheel_Q):
    """Physical outputs of rail states (arrays with a leading time axis or single states)."""
    M, V = model.internal_forces(u, v, a, active, wheel_y, wheel_Q)
    return {"sleeper_force": model.sleeper_forces(u, v, active),
            "ballast_force": model.ballast_forces(u, v, active),
            "rail_deflection": model.deflection(u), "rail_moment": M, "rail_shear": V,
            "rail_deflection_at_sleepers": model.deflection(u)[..., model.sleeper_node]}


def run_rail(sc: Scenario, method, model: RailModel | None = None, progress=None):
    """Whole run of the rail solver for ``method``; returns dict of arrays over output steps
    (index 0 = t = 0): t, wheel_y, and :func:`rail_outputs`."""
    model = model or rail_model(sc)
    veh = sc.vehicle
    nt = sc.n_output
    t = np.arange(nt + 1) * sc.output_dt
    wy = veh.wheel_positions(t)
    Q = veh.wheel_loads
    if method == "static":
        st = StaticSolver(model.system)
        F = point_load_matrix(model.node_y, model.system.node_w, model.system.n, wy, Q)
        if model.system.f_const is not None:
            F += model.system.f_const[:, None]
        if model.system.switch.count == 0:
            U = st.solve(F).T
            act = np.ones((nt + 1, 0), bool)
        else:
            U = np.empty((nt + 1, model.system.n))
            act = np.empty((nt + 1, model.system.switch.count), bool)
            for k in range(nt + 1):
                U[k] = st.solve(F[:, k])
                act[k] = st.active
                if progress and k % 200 == 0:
                    progress(k, nt)
        Vz = np.zeros_like(U)
        out = rail_outputs(model, U, Vz, Vz, act, wy, Q)
        unsettled = st.unsettled
    else:
        nm = NewmarkSolver(model.system, sc.run["time_step"])
        nm.start_static(0.0, wheel_y=wy[0], wheel_Q=Q)
        U0, V0, A0, act0 = nm.u[:, 0].copy(), nm.v[:, 0].copy(), nm.a[:, 0].copy(), nm.active.copy()
        y0 = veh.start_position - veh.axle_offsets
        chunks = [(U0[None], V0[None], A0[None], act0[None])]
        every = sc.output_every
        block = max(1, min(nt, 200))
        done = 0
        while done < nt:
            nb = min(block, nt - done)
            chunks.append(nm.advance(nb * every, wheel_y0=y0, wheel_speed=veh.speed, wheel_Q=Q,
                                     record=True, out_every=every))
            done += nb
            if progress:
                progress(done, nt)
        U, V, A, act = (np.concatenate([c[i] for c in chunks]) for i in range(4))
        out = rail_outputs(model, U, V, A, act, wy, Q)
        unsettled = nm.unsettled
    out.update(t=t, wheel_y=wy, wheel_Q=np.broadcast_to(Q, wy.shape).copy(), unsettled=unsettled)
    return out


# ------------------------------------------------------------------------------ sleepers
class SleeperStepper:
    """Sleeper solver for one method and one sleeper type, for ``m`` sleepers at once (they share
    the matrices; with ``tensionless`` each sleeper gets its own solver). Inputs per output step:
    rail-seat forces of shape (2, m) (left, right; N, compression positive)."""

    def __init__(self, model: SleeperModel, method, time_step, output_every, n_sleepers=1):
        if method not in ("static", "dynamic"):
            raise ValueError(f"method must be static or dynamic, got {method!r}")
        self.model, self.method, self.m = model, method, int(n_sleepers)
        self.dt, self.every = float(time_step), int(output_every)
        sysm = model.system
        self.nonlinear = sysm.switch.count > 0
        self.static = [StaticSolver(sysm) for _ in range(self.m if self.nonlinear else 1)]
        if not self.nonlinear:
            # unit responses: u = F_L u_L + F_R u_R + u_0 (superposition)
            f = np.column_stack([sysm.P, sysm.f_const if sysm.f_const is not None else np.zeros(sysm.n)])
            self.unit = self.static[0].solve(f)
        if method == "dynamic":
            cols = 1 if self.nonlinear else self.m
            self.newmark = [NewmarkSolver(sysm, self.dt, ncols=cols)
                            for _ in range(self.m if self.nonlinear else 1)]
        else:
            self.newmark = None
        self.F = np.zeros((2, self.m))
        self.t = 0.0

    def static_solution(self, F):
        """Static displacements (n, m) for rail-seat forces F (2, m)."""
        F = np.asarray(F, float).reshape(2, self.m)
        if not self.nonlinear:
            return self.unit[:, :2] @ F + self.unit[:, 2:3]
        out = np.empty((self.model.system.n, self.m))
        for j, st in enumerate(self.static):
            out[:, j] = st.solve(self.model.system.load(h=F[:, j]))[:, 0]
        return out

    def _active(self):
        if not self.nonlinear:
            return np.ones((self.m, 0), bool)
        src = self.newmark if self.newmark is not None else self.static
        return np.stack([s.active.copy() for s in src])

    def reset(self, t, F) -> State:
        """Start (or restart) in static equilibrium under rail-seat forces F (2, m) at time t."""
        self.t = float(t)
        self.F = np.asarray(F, float).reshape(2, self.m).copy()
        if self.newmark is None:
            u = self.static_solution(self.F)
            z = np.zeros_like(u)
            return State(self.t, u, z, z, self._active())
        if not self.nonlinear:
            self.newmark[0].start_static(t, h=self.F)
        else:
            for j, nm in enumerate(self.newmark):
                nm.start_static(t, h=self.F[:, j])
        return self._nm_state()

    def step(self, F) -> State:
        """Advance one output step to the new rail-seat forces F (2, m), reached linearly."""
        F = np.asarray(F, float).reshape(2, self.m)
        self.t += self.every * self.dt
        if self.newmark is None:
            self.F = F.copy()
            u = self.static_solution(F)
            z = np.zeros_like(u)
            return State(self.t, u, z, z, self._active())
        if not self.nonlinear:
            self.newmark[0].advance(self.every, H0=self.F, H1=F)
        else:
            for j, nm in enumerate(self.newmark):
                nm.advance(self.every, H0=self.F[:, j], H1=F[:, j])
        self.F = F.copy()
        return self._nm_state()

    def _nm_state(self):
        if not self.nonlinear:
            nm = self.newmark[0]
            return State(self.t, nm.u.copy(), nm.v.copy(), nm.a.copy(), self._active())
        cat = lambda k: np.column_stack([getattr(nm, k)[:, 0] for nm in self.newmark])
        return State(self.t, cat("u"), cat("v"), cat("a"), self._active())


def run_sleepers(sc: Scenario, type_name, method, forces, model: SleeperModel | None = None,
                 progress=None):
    """Whole run of ``m`` sleepers: ``forces`` (nt+1, 2, m) rail-seat forces at the output steps.
    Returns dict of arrays (nt+1, m, n_nodes) for w, p, M, V and (nt+1, m) p_mean, dp."""
    model = model or sleeper_model(sc, type_name)
    forces = np.asarray(forces, float)
    nt1, _, m = forces.shape
    stp = SleeperStepper(model, method, sc.run["time_step"], sc.output_every, m)
    n = model.system.n
    U = np.empty((nt1, m, n))                 # (time, sleeper, DOF)
    V = np.zeros((nt1, m, n))
    A = np.zeros((nt1, m, n))
    act = np.ones((nt1, m, model.system.switch.count), bool)
    if method == "static" and not stp.nonlinear:
        U[:] = np.einsum("kn,tkm->tmn", stp.unit[:, :2].T, forces) + stp.unit[:, 2][None, None]
    elif method == "dynamic" and not stp.nonlinear:
        nm = stp.newmark[0]
        nm.start_static(0.0, h=forces[0])
        U[0], V[0], A[0] = nm.u.T, nm.v.T, nm.a.T
        rec = nm.run_history(sc.output_every, forces)
        U[1:], V[1:], A[1:] = rec["u"], rec["v"], rec["a"]
    else:
        s = stp.reset(0.0, forces[0])
        U[0], V[0], A[0], act[0] = s.u.T, s.v.T, s.a.T, s.active
        for k in range(1, nt1):
            s = stp.step(forces[k])
            U[k], V[k], A[k], act[k] = s.u.T, s.v.T, s.a.T, s.active
            if progress and k % 200 == 0:
                progress(k, nt1 - 1)
    h = np.transpose(forces, (0, 2, 1))
    res = model.response(U, V, A, act if stp.nonlinear else None, h)
    res["y"] = model.y
    res["forces"] = forces
    res["bearing_force"] = model.bearing_force(U, act if stp.nonlinear else None)
    return res

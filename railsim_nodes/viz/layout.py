"""How a railsim run looks in Rerun, shared by the live bridge (``rerun_bridge``) and the offline
converter (``railsim view``) so that both write the same entities: entity paths, display scales,
colours, static context, the blueprint, and columnar senders (``rr.send_columns``).

Every value is stored in SI units (m, N, Pa) on two timelines: ``sim_time`` (a duration, the
header stamp of the message) and ``step`` (the output step index). 2D views have isotropic axes,
so each line-strip entity carries a static ``Transform3D`` that scales its vertical axis for
display only; the stored points stay SI (x = position in m, y = the quantity). Downward is
positive in Rerun's 2D views, as are deflection, load and pressure here.

Entities (``{t}`` sleeper type, ``{s}`` sleeper id)::

    axles/position                 Scalars, m, one series per axle
    axles/load                     Scalars, N, axle load (left + right wheel), one series per axle
    rail/deflection                LineStrips2D (y m, w m), left rail, one strip per step
    rail/wheels                    Arrows2D, left wheel loads pointing down at the wheels (y m, Q N)
    rail/undeformed, rail/sleepers static: the undeformed rail line, the sleeper positions
    sleeper_forces/per_sleeper     Scalars, N, left rail-seat force, one series per sleeper
    sleeper_forces/max             Scalars, N, maximum over sleepers and both rail seats
    sleepers/{t}/{s}/deflection    LineStrips2D (y m, w m) along the sleeper, per step
    sleepers/{t}/{s}/pressure      LineStrips2D (y m, p Pa), per step
    sleepers/{t}/{s}/envelope      LineStrips2D (y m, max over steps <= k of p Pa), per step
    sleepers/{t}/{s}/mean_pressure Scalars, Pa, bearing-area mean pressure
    sleepers/{t}/{s}/delta_p       Scalars, Pa, max - min of p along the sleeper
    sleepers/{t}/{s}/mean_free_map Tensor (time, y), Pa, p - p_mean, static, logged once at the end
    sleepers/{t}/{s}/undeformed    static: the undeformed sleeper line
    run/status                     TextLog: run status changes (RunStatus.message)
    run/sources                    TextLog: which module produced a topic, logged on every change
"""
from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

APP_ID = "railsim"
TIMELINE = "sim_time"
STEP_TIMELINE = "step"

AXLE_POSITION = "axles/position"
AXLE_LOAD = "axles/load"
RAIL_DEFLECTION = "rail/deflection"
RAIL_WHEELS = "rail/wheels"
RAIL_UNDEFORMED = "rail/undeformed"
RAIL_SLEEPERS = "rail/sleepers"
FORCE_PER_SLEEPER = "sleeper_forces/per_sleeper"
FORCE_MAX = "sleeper_forces/max"
STATUS = "run/status"
SOURCES = "run/sources"

# Display-only vertical scales of the 2D views (display units per SI unit; x is always metres).
RAIL_W_SCALE = 2000.0            # rail deflection: 1 mm -> 2 display m
WHEEL_LOAD_SCALE = 2.5e-5        # wheel load arrows: 100 kN -> 2.5 display m
SLEEPER_W_SCALE = 500.0          # sleeper deflection: 1 mm -> 0.5 display m
PRESSURE_SCALE = 5e-6            # ballast pressure: 200 kPa -> 1 display m

GREY = (150, 150, 150)
RED = (214, 39, 40)
TYPE_COLORS = {"standard": (31, 119, 180), "innovative": (255, 127, 14)}
_PALETTE = [(44, 160, 44), (148, 103, 189), (140, 86, 75), (227, 119, 194), (23, 190, 207)]


def sleeper_path(type_name, sleeper_id, leaf=None):
    """``sleepers/{type}/{id}[/{leaf}]``."""
    p = f"sleepers/{rr.escape_entity_path_part(str(type_name))}/{int(sleeper_id)}"
    return f"{p}/{leaf}" if leaf else p


def type_color(type_name, index=0):
    return TYPE_COLORS.get(type_name, _PALETTE[index % len(_PALETTE)])


def _ui(points):
    return rr.components.Radius.ui_points(points)


# ---------------------------------------------------------------------------------- time columns
def time_columns(ns, steps):
    """The two index columns: ``sim_time`` from stamps in ns (exact) and ``step``. The send_*
    functions build them from ``ns``/``steps`` unless given ``indexes`` (reused across entities
    that share their rows)."""
    return [rr.TimeColumn(TIMELINE, duration=np.asarray(ns, dtype=np.int64).astype("timedelta64[ns]")),
            rr.TimeColumn(STEP_TIMELINE, sequence=np.asarray(steps, dtype=np.int64))]


def send_scalars(rec, path, ns, steps, values, indexes=None):
    """One row per step: ``values`` (rows,) or (rows, n series)."""
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 1:
        cols = rr.Scalars.columns(scalars=v)
    else:
        cols = rr.Scalars.columns(scalars=v.reshape(-1)).partition(np.full(len(v), v.shape[1]))
    rec.send_columns(path, indexes=indexes or time_columns(ns, steps), columns=cols)


def send_strips(rec, path, ns, steps, x, values, indexes=None):
    """One line strip per step through (x, value): ``x`` (n,) shared or one array per row,
    ``values`` (rows, n) or a list of arrays (lengths may differ between rows)."""
    shared = isinstance(x, np.ndarray) and x.ndim == 1
    if not isinstance(values, np.ndarray) and len({len(v) for v in values}) == 1 and \
            (shared or len({len(a) for a in x}) == 1):
        values = np.stack(values)                 # equal lengths: one (rows, n, 2) block, ~2x faster
        x = x if shared else np.stack(x)
    if isinstance(values, np.ndarray) and values.ndim == 2 and (shared or np.shape(x) == values.shape):
        pts = np.empty(values.shape + (2,), dtype=np.float32)
        pts[..., 0] = x
        pts[..., 1] = values
        strips = pts
    else:
        xs = [x] * len(values) if shared else x
        strips = [np.column_stack([np.asarray(a, np.float64), np.asarray(b, np.float64)]).astype(np.float32)
                  for a, b in zip(xs, values)]
    rec.send_columns(path, indexes=indexes or time_columns(ns, steps), columns=rr.LineStrips2D.columns(strips=strips))


def send_wheel_arrows(rec, ns, steps, positions, loads, indexes=None):
    """Arrows pointing down onto the undeformed rail at every wheel: (rows, n_axles) each."""
    y = np.asarray(positions, np.float64)
    q = np.asarray(loads, np.float64)
    n = y.shape[1]
    origins = np.stack([y, -q], axis=-1).reshape(-1, 2)
    vectors = np.stack([np.zeros_like(q), q], axis=-1).reshape(-1, 2)
    cols = rr.Arrows2D.columns(origins=origins, vectors=vectors).partition(np.full(len(y), n))
    rec.send_columns(RAIL_WHEELS, indexes=indexes or time_columns(ns, steps), columns=cols)


def send_text(rec, path, ns, steps, texts, levels, indexes=None):
    rec.send_columns(path, indexes=indexes or time_columns(ns, steps),
                     columns=rr.TextLog.columns(text=list(texts), level=list(levels)))


# ---------------------------------------------------------------------------------- static context
def log_styles(rec):
    """Static styles and display transforms of the fixed entities (call once per recording)."""
    rec.log(RAIL_DEFLECTION, rr.Transform3D(scale=[1.0, RAIL_W_SCALE, 1.0]),
            rr.LineStrips2D.from_fields(colors=[(31, 119, 180)], radii=_ui(1.5)), static=True)
    rec.log(RAIL_WHEELS, rr.Transform3D(scale=[1.0, WHEEL_LOAD_SCALE, 1.0]),
            rr.Arrows2D.from_fields(colors=[RED], radii=_ui(2.0)), static=True)
    rec.log(FORCE_MAX, rr.SeriesLines(names="max over sleepers", colors=RED, widths=2.5), static=True)


def log_rail_static(rec, rail_y):
    """The undeformed rail line over the rail nodes ``rail_y`` (m)."""
    y0, y1 = float(np.min(rail_y)), float(np.max(rail_y))
    rec.log(RAIL_UNDEFORMED, rr.LineStrips2D([[(y0, 0.0), (y1, 0.0)]], colors=GREY, radii=_ui(0.75)), static=True)


def log_sleepers_static(rec, positions, sleeper_ids):
    """Sleeper positions (m) on the rail view and the names of the per-sleeper force series."""
    pos = np.asarray(positions, np.float64)
    rec.log(RAIL_SLEEPERS, rr.Points2D(np.column_stack([pos, np.zeros_like(pos)]), colors=GREY, radii=_ui(2.5)),
            static=True)
    rec.log(FORCE_PER_SLEEPER, rr.SeriesLines(names=[f"sleeper {int(i)}" for i in sleeper_ids],
                                              widths=[1.0] * len(pos)), static=True)


def log_axles_static(rec, n_axles):
    names = [f"axle {i + 1}" for i in range(int(n_axles))]
    rec.log(AXLE_POSITION, rr.SeriesLines(names=names), static=True)
    rec.log(AXLE_LOAD, rr.SeriesLines(names=names), static=True)


def log_group_static(rec, type_name, sleeper_id, y, index=0):
    """Styles, display transforms and the undeformed line of one watched sleeper of one type."""
    c = type_color(type_name, index)
    dark = tuple(int(v * 0.55) for v in c)
    y0, y1 = float(np.min(y)), float(np.max(y))
    rec.log(sleeper_path(type_name, sleeper_id, "undeformed"),
            rr.LineStrips2D([[(y0, 0.0), (y1, 0.0)]], colors=GREY, radii=_ui(0.75)), static=True)
    rec.log(sleeper_path(type_name, sleeper_id, "deflection"), rr.Transform3D(scale=[1.0, SLEEPER_W_SCALE, 1.0]),
            rr.LineStrips2D.from_fields(colors=[c], radii=_ui(1.5)), static=True)
    rec.log(sleeper_path(type_name, sleeper_id, "pressure"), rr.Transform3D(scale=[1.0, PRESSURE_SCALE, 1.0]),
            rr.LineStrips2D.from_fields(colors=[c], radii=_ui(1.5)), static=True)
    rec.log(sleeper_path(type_name, sleeper_id, "envelope"), rr.Transform3D(scale=[1.0, PRESSURE_SCALE, 1.0]),
            rr.LineStrips2D.from_fields(colors=[dark], radii=_ui(1.0)), static=True)
    rec.log(sleeper_path(type_name, sleeper_id, "mean_pressure"),
            rr.SeriesLines(names=f"{type_name} {sleeper_id}: mean p", colors=c, widths=1.5), static=True)
    rec.log(sleeper_path(type_name, sleeper_id, "delta_p"),
            rr.SeriesLines(names=f"{type_name} {sleeper_id}: Δp", colors=dark, widths=1.5), static=True)


def log_mean_free_map(rec, type_name, sleeper_id, pmf, first_step, y):
    """The time-distance map of the mean-free pressure p - p_mean (rows: steps from
    ``first_step``, columns: the sleeper nodes ``y``), static, once."""
    a = np.asarray(pmf, dtype=np.float32)
    finite = a[np.isfinite(a)]
    lim = float(np.abs(finite).max()) if finite.size else 1.0
    lim = lim or 1.0
    dims = [f"time (steps {first_step}-{first_step + len(a) - 1})",
            f"y ({len(y)} nodes, {float(np.min(y)):.2f}-{float(np.max(y)):.2f} m)"]
    rec.log(sleeper_path(type_name, sleeper_id, "mean_free_map"),
            rr.Tensor(a, dim_names=dims, value_range=(-lim, lim)), static=True)


# ---------------------------------------------------------------------------------- blueprint
def blueprint(groups, sleeper_y_range=None, peak_pressure=None):
    """The layout: rail, sleeper forces and axles on top; per sleeper type the deflection and
    pressure (with envelope) of every watched sleeper, the mean-free pressure maps and, when two or
    more types ran, their pressure envelopes side by side (same scale) with mean pressure and Δp.

    ``groups``: (sleeper type, sleeper id) pairs in display order; ``sleeper_y_range`` (m) and
    ``peak_pressure`` (Pa), when known, fix the bounds of the comparison views."""
    groups = list(dict.fromkeys((str(t), int(s)) for t, s in groups))
    types = list(dict.fromkeys(t for t, _ in groups))
    top = rrb.Horizontal(
        rrb.Spatial2DView(name=f"Rail deflection w(y), ↓ x{RAIL_W_SCALE:g}; wheel loads", origin="/rail"),
        rrb.TimeSeriesView(name="Sleeper forces [N]: every sleeper, red: max over sleepers", origin="/sleeper_forces",
                           plot_legend=rrb.PlotLegend(visible=False)),
        rrb.Vertical(rrb.TimeSeriesView(name="Axle positions [m]", origin="/" + AXLE_POSITION),
                     rrb.TimeSeriesView(name="Axle loads [N]", origin="/" + AXLE_LOAD)),
        column_shares=[2.2, 2.0, 1.0])
    panels = (rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
              rrb.TimePanel(state="collapsed", timeline=TIMELINE, playback_speed=0.1))
    if not groups:
        return rrb.Blueprint(rrb.Vertical(top), *panels)
    per_type = []
    for t in types:
        cells = []
        for tt, s in groups:
            if tt != t:
                continue
            base = "/" + sleeper_path(t, s)
            cells.append(rrb.Vertical(
                rrb.Spatial2DView(name=f"{t} {s}: deflection, ↓ x{SLEEPER_W_SCALE:g}",
                                  origin="/", contents=[f"{base}/deflection", f"{base}/undeformed"]),
                rrb.Spatial2DView(name=f"{t} {s}: pressure + envelope, ↓ {PRESSURE_SCALE * 1e3:g} m/kPa",
                                  origin="/", contents=[f"{base}/pressure", f"{base}/envelope", f"{base}/undeformed"])))
        per_type.append(rrb.Horizontal(*cells, name=f"{t} sleeper"))
    maps = rrb.Horizontal(*[rrb.TensorView(name=f"{t} {s}: p - p_mean [Pa], time ↓, y →",
                                           origin="/" + sleeper_path(t, s, "mean_free_map"),
                                           scalar_mapping=rrb.TensorScalarMapping(colormap="CyanToYellow"),
                                           view_fit="Fill") for t, s in groups],
                          name="Mean-free pressure maps")
    tabs = per_type + [maps]
    if len(types) >= 2:
        bounds = None
        if sleeper_y_range is not None and peak_pressure:
            y0, y1 = sleeper_y_range
            top_p = 1.1 * peak_pressure * PRESSURE_SCALE
            bounds = rrb.VisualBounds2D(x_range=[y0 - 0.05, y1 + 0.05], y_range=[-0.15 * top_p, top_p])
        side = [rrb.Spatial2DView(name=f"{t}: pressure envelopes, ↓ {PRESSURE_SCALE * 1e3:g} m/kPa", origin="/",
                                  contents=[f"/{sleeper_path(t, s)}/{leaf}" for tt, s in groups if tt == t
                                            for leaf in ("envelope", "undeformed")],
                                  visual_bounds=bounds) for t in types]
        comp = rrb.Vertical(
            rrb.Horizontal(*side),
            rrb.TimeSeriesView(name="Mean pressure and Δp [Pa], " + " vs ".join(types), origin="/sleepers",
                               contents=[f"/{sleeper_path(t, s)}/{leaf}" for t, s in groups
                                         for leaf in ("mean_pressure", "delta_p")]),
            row_shares=[1.6, 1.0], name=" vs ".join(types))
        tabs = [comp] + tabs
    return rrb.Blueprint(
        rrb.Vertical(top, rrb.Tabs(*tabs, active_tab=0), row_shares=[1.0, 1.3]), *panels)

"""Offline conversion of a railsim recording to a Rerun ``.rrd`` with the shared layout, in bulk
(one ``rr.send_columns`` per entity): the default recording (1801 steps) takes ~1 s."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import rerun as rr

from . import layout as L
from .mcap_input import Recording, Series, read_recording


def convert_file(mcap_path, rrd_path, decoder="auto", recording_id=None):
    """Read ``mcap_path`` and write ``rrd_path``. Returns a dict of counts and timings (s)."""
    t0 = time.perf_counter()
    run = read_recording(mcap_path, decoder)
    t1 = time.perf_counter()
    stats = write_rrd(run, rrd_path, recording_id=recording_id, name=Path(mcap_path).stem)
    t2 = time.perf_counter()
    stats.update(read_s=t1 - t0, write_s=t2 - t1, total_s=t2 - t0, messages=run.messages,
                 truncated=run.truncated)
    return stats


def groups_of(run: Recording):
    return list(run.sleepers)


def write_rrd(run: Recording, rrd_path, recording_id=None, name="railsim"):
    """Write the whole recording ``run`` to ``rrd_path`` (blueprint included)."""
    rrd_path = Path(rrd_path)
    rrd_path.parent.mkdir(parents=True, exist_ok=True)
    groups = groups_of(run)
    y_range, peak = None, None
    if run.sleepers:
        ys = [_shared(s.fields["y"]) for s in run.sleepers.values()]
        ys = [y for y in ys if y is not None]
        if ys:
            y_range = (min(float(y.min()) for y in ys), max(float(y.max()) for y in ys))
        peaks = [float(np.max(s.fields["p"])) for s in run.sleepers.values() if isinstance(s.fields["p"], np.ndarray)]
        peak = max(peaks) if peaks else None
    rec = rr.RecordingStream(L.APP_ID, recording_id=recording_id)
    try:
        rec.save(str(rrd_path), default_blueprint=L.blueprint(groups, y_range, peak))
        rec.send_recording_name(name)
        L.log_styles(rec)
        _axles(rec, run.axles)
        _forces(rec, run.forces)
        _rail(rec, run.rail)
        for i, (key, s) in enumerate(run.sleepers.items()):
            _sleeper(rec, key, s, i)
        _status(rec, run)
        rec.flush()
    finally:
        rec.disconnect()
    return {"steps": int(len(run.forces)) if run.forces is not None else 0, "groups": groups,
            "bytes": rrd_path.stat().st_size}


def _shared(x):
    return x if isinstance(x, np.ndarray) and x.ndim == 1 else None


def _axles(rec, s: Series | None):
    if s is None:
        return
    pos, ql, qr = s.fields["position"], s.fields["load_left"], s.fields["load_right"]
    if not isinstance(pos, np.ndarray) or pos.ndim != 2:      # the vehicle changed: skip the axles
        return
    L.log_axles_static(rec, pos.shape[1])
    L.send_scalars(rec, L.AXLE_POSITION, s.ns, s.step, pos)
    L.send_scalars(rec, L.AXLE_LOAD, s.ns, s.step, ql + qr)
    L.send_wheel_arrows(rec, s.ns, s.step, pos, ql)


def _forces(rec, s: Series | None):
    if s is None:
        return
    pos, ids = s.fields["position"], s.fields["sleeper_id"]
    left, right = s.fields["left"], s.fields["right"]
    if isinstance(pos, np.ndarray) and pos.ndim == 1:
        L.log_sleepers_static(rec, pos, ids if isinstance(ids, np.ndarray) and ids.ndim == 1 else range(len(pos)))
    if isinstance(left, np.ndarray):
        L.send_scalars(rec, L.FORCE_PER_SLEEPER, s.ns, s.step, left)
        L.send_scalars(rec, L.FORCE_MAX, s.ns, s.step, np.maximum(left.max(axis=1), right.max(axis=1)))
    else:
        L.send_scalars(rec, L.FORCE_MAX, s.ns, s.step,
                       [max(np.max(a), np.max(b)) for a, b in zip(left, right)])
    _sources(rec, "sleeper_forces", s)


def _rail(rec, s: Series | None):
    if s is None:
        return
    y = s.fields["y"]
    L.log_rail_static(rec, y if _shared(y) is not None else y[0])
    L.send_strips(rec, L.RAIL_DEFLECTION, s.ns, s.step, y, s.fields["deflection"])


def _sleeper(rec, key, s: Series, index):
    tn, sid = key
    y, w, p = s.fields["y"], s.fields["w"], s.fields["p"]
    L.log_group_static(rec, tn, sid, y if _shared(y) is not None else y[0], index)
    L.send_strips(rec, L.sleeper_path(tn, sid, "deflection"), s.ns, s.step, y, w)
    L.send_strips(rec, L.sleeper_path(tn, sid, "pressure"), s.ns, s.step, y, p)
    L.send_scalars(rec, L.sleeper_path(tn, sid, "mean_pressure"), s.ns, s.step, s.fields["p_mean"])
    L.send_scalars(rec, L.sleeper_path(tn, sid, "delta_p"), s.ns, s.step, s.fields["dp"])
    _sources(rec, L.sleeper_path(tn, sid), s)
    if _shared(y) is None or not isinstance(p, np.ndarray):
        return                       # the mesh changed within the run: no envelope / map
    env = np.maximum.accumulate(p, axis=0)
    L.send_strips(rec, L.sleeper_path(tn, sid, "envelope"), s.ns, s.step, y, env)
    first, last = int(s.step[0]), int(s.step[-1])
    pmf = np.full((last - first + 1, len(y)), np.nan)
    pmf[s.step - first] = p - np.asarray(s.fields["p_mean"])[:, None]
    L.log_mean_free_map(rec, tn, sid, pmf, first, y)


def _sources(rec, what, s: Series):
    """A text line whenever the producing module of ``what`` changes (e.g. after a swap)."""
    idx = [i for i, src in enumerate(s.sources) if src and (i == 0 or src != s.sources[i - 1])]
    if idx:
        L.send_text(rec, L.SOURCES, s.ns[idx], s.step[idx], [f"{what}: from {s.sources[i]}" for i in idx],
                    ["INFO"] * len(idx))


def _status(rec, run: Recording):
    rows, last = [], None
    for ns, step, text, finished, aborted in run.status:
        if text != last:
            rows.append((ns, max(step, 0), text, "ERROR" if aborted else ("WARN" if "wait" in text else "INFO")))
            last = text
    if run.truncated:
        ns = int(run.forces.ns[-1]) if run.forces is not None else 0
        step = int(run.forces.step[-1]) if run.forces is not None else 0
        rows.append((ns, step, f"recording incomplete: {run.truncated}", "WARN"))
    if rows:
        ns, steps, texts, levels = zip(*rows)
        L.send_text(rec, L.STATUS, ns, steps, texts, levels)

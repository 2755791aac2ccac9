"""The batch command end to end on the built-in default scenario: files, and physical invariants of
what it wrote (equilibrium, static vs dynamic at low speed, standard vs innovative)."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from railsim_nodes.physics.config import load_scenario


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    out = tmp_path_factory.mktemp("batch")
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    r = subprocess.run([sys.executable, "-m", "railsim_nodes.cli", "batch", "default", "--out", str(out)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    return out, r, json.loads((out / "summary.json").read_text()), dict(np.load(out / "results.npz"))


def test_files_and_progress(batch):
    out, r, summary, _ = batch
    for f in ["summary.json", "results.npz", "axle_load_distribution.png", "sleeper_force_time.png",
              "sleeper_snapshots.png", "mean_free_pressure_map.png", "sleeper_type_comparison.png"]:
        assert (out / f).stat().st_size > 1000, f
    import matplotlib.image as mpimg
    img = mpimg.imread(out / "mean_free_pressure_map.png")
    assert img.shape[0] > 300 and img[..., :3].std() > 0.05      # a real picture, not blank
    assert "100%" in r.stderr and "rail dynamic" in r.stderr       # progress is shown


def test_summary_contents(batch):
    _, _, s, _ = batch
    for m in ("static", "dynamic"):
        assert s["rail"][m]["peak_sleeper_force_N"] > 0
        assert s["timings_s"][f"rail_{m}"] > 0
    rows = {r["method"]: r for r in s["method_comparison"]}
    assert rows["dynamic"]["difference_pct"] == 0.0 and rows["static"]["run_time_s"] > 0
    assert "static_vs_dynamic_peak_sleeper_force" in s["relative_difference_pct"]
    for tn in ("standard", "innovative"):
        for m in ("static", "dynamic"):
            d = s["sleepers"][tn][m]
            assert d["peak_pressure_Pa"] >= d["mean_pressure_Pa"] > 0 and d["dp_max_Pa"] > 0
    ald = s["axle_load_distribution"]
    assert len(ald["force_N"]) == 50 and max(ald["relative_pct"]) < 100


def test_equilibrium_in_results(batch):
    _, _, s, a = batch
    sc = load_scenario("default")
    Q = sc.vehicle.wheel_loads.sum()
    F = a["rail_static_sleeper_force"]
    # static rail: supports carry exactly the wheel loads at every step (all axles on the rail)
    np.testing.assert_allclose(F.sum(axis=1), Q, rtol=1e-9)
    np.testing.assert_allclose(a["axle_load_distribution_force_N"].sum(), s["axle_load_distribution"]["wheel_load_N"], rtol=1e-9)
    # sleepers: bearing-area mean pressure * bearing area = both rail-seat forces (static; the mean
    # is a trapezoid rule on 10 mm nodes, so 1e-4)
    for tn in ("standard", "innovative"):
        spec = sc.sleeper_types[tn]
        Fw = a[f"rail_{sc.rail_solver['feeds_sleepers']}_sleeper_force"][:, a["watched"]]   # what fed them
        area = np.trapezoid(spec.width_bottom(a[f"sleeper_{tn}_y"]), a[f"sleeper_{tn}_y"])
        pm = a[f"sleeper_{tn}_static_p_mean"]
        big = Fw > 1e3
        np.testing.assert_allclose((pm * area)[big], 2 * Fw[big], rtol=1e-4)
        # mean-free pressure has zero bearing-area mean at every step
        pmf = a[f"sleeper_{tn}_dynamic_p"] - a[f"sleeper_{tn}_dynamic_p_mean"][..., None]
        b = spec.width_bottom(a[f"sleeper_{tn}_y"])
        resid = np.trapezoid(pmf * b, a[f"sleeper_{tn}_y"], axis=-1) / area
        assert np.abs(resid).max() < 1e-9 * np.abs(pmf).max() + 1e-6


def test_low_speed_dynamic_close_to_static(batch):
    _, _, s, a = batch
    # 100 km/h is ~3 % of the critical speed: dynamic and static peaks agree within 2 %
    assert abs(s["relative_difference_pct"]["static_vs_dynamic_peak_sleeper_force"]) < 2.0
    for tn in ("standard", "innovative"):
        d = s["sleeper_method_comparison"][tn]
        assert abs(d["difference_pct"]) < 2.0


def test_innovative_sleeper_lowers_pressure(batch):
    _, _, s, _ = batch
    comp = {r["type"]: r for r in s["sleeper_type_comparison"]}
    std, inn = comp["standard"], comp["innovative"]
    # same rail-seat forces on a larger bearing area: mean pressure scales ~ 1/area
    assert inn["mean_pressure_Pa"] == pytest.approx(std["mean_pressure_Pa"] * std["bearing_area_m2"] / inn["bearing_area_m2"], rel=0.01)
    assert inn["peak_pressure_Pa"] < std["peak_pressure_Pa"] and inn["dp_max_Pa"] < std["dp_max_Pa"]

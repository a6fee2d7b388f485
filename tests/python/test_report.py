"""End to end on synthetic bags with known answers: sweep-style folders ->
report.py -> results.json."""
import io
import json
import math
import os
import shutil
import tempfile
import types
import unittest
from unittest import mock

import numpy as np

import _paths  # noqa: F401
import synthbag
from analysis import drag_law, report, stress_field, surface_stress
from sweep import run_name

F_Y = {0.75: 0.011, 0.80: 0.018}
A_FIT = {0.75: 14.0, 0.80: 25.0}
E_N, E_T = 0.7, 0.4
THETA0, C_FACTOR = 1.1, 1.3
XX_FACTOR, XY_FACTOR = 2.0, 1.0
D = 10.0


def velocity_signal(V, rng, n_cycles=200, dt=0.5):
    """Sawtooth around V: each cycle rises over 8 samples and drops in one,
    drops alternating x = 1 and x = 1e-3 of the scale ((D/d)^2+1) dV/V."""
    v, cur = [], V
    for k in range(n_cycles):
        x = 1.0 if k % 2 == 0 else 1e-3
        dV = x * V / (D ** 2 + 1) * math.exp(rng.normal(0, 0.05))
        for _ in range(8):
            cur += dV / 8
            v.append(cur)
        cur -= dV
        v.append(cur)
    v = np.array(v)
    v += V - v.mean()
    return np.arange(v.size) * dt, v


def stress_grid_msgs(F, xi, yi, t_end):
    h, nx, ny = 1.0, 60, 60
    ox, oy = -30.0, -30.0
    xs = ox + (np.arange(nx) + 0.5) * h
    ys = oy + (np.arange(ny) + 0.5) * h
    X, Y = np.meshgrid(xs, ys)
    sxx, sxy, syy = stress_field.airy_stress(X - xi, Y - yi, F, D, THETA0)
    r = np.hypot(X - xi, Y - yi)
    inside = r < D / 2
    p0 = 3e-4   # a uniform confining pressure, invisible to the annulus ratio
    z = np.zeros(nx * ny)
    out = []
    for t in (t_end / 2, t_end):
        out.append(dict(t=t, origin_x=ox, origin_y=oy, cell_size=h, nx=nx, ny=ny, kernel_width=2.0,
                        averaging_window=t_end / 2, samples=10, intruder_frame=False,
                        contact_xx=np.where(inside, 0, XX_FACTOR * sxx + p0).ravel(),
                        contact_xy=np.where(inside, 0, XY_FACTOR * sxy).ravel(),
                        contact_yx=np.where(inside, 0, XY_FACTOR * sxy).ravel(),
                        contact_yy=np.where(inside, 0, syy + p0).ravel(),
                        kinetic_xx=z, kinetic_xy=z, kinetic_yx=z, kinetic_yy=z))
    return out


class TestReportEndToEnd(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        sweep = os.path.join(cls.tmp.name, "synthetic")
        rng = np.random.default_rng(7)
        th = -math.pi + (np.arange(36) + 0.5) * 2 * math.pi / 36
        for phi in (0.75, 0.80):
            forces = [0.006, 0.016, 0.024, 0.03, 0.04, 0.05] if phi == 0.80 else [0.006, 0.009, 0.015, 0.02, 0.03]
            for F in forces:
                for seed in (1, 2, 3, 4):
                    d = os.path.join(sweep, run_name(phi, F, D, seed))
                    os.makedirs(d)
                    V0 = math.sqrt(max(F - F_Y[phi], 0) / A_FIT[phi])
                    moving = V0 > 0
                    surfaces, grids, pose = [], [], []
                    if moving:
                        V = V0 * (1 + rng.normal(0, 0.01))
                        t, v = velocity_signal(V, rng)
                        x = np.concatenate([[0], np.cumsum(v[:-1]) * 0.5])
                        pose = list(zip(t, x, np.zeros_like(t)))
                    else:
                        t = np.arange(0, 100, 0.5)
                        v = np.zeros_like(t)
                        C = C_FACTOR * surface_stress.eq7_C(F, D, THETA0)
                        for k in range(4):
                            s = surface_stress.gaussian(th, C, THETA0) + rng.normal(0, 0.03 * C, th.size)
                            surfaces.append(dict(t=25.0 * (k + 1), intruder_diameter=D, averaging_window=25.0,
                                                 samples=25, theta=th, sigma_rr=s))
                        xi = 7.3   # at rest, away from the grid centre
                        pose = [(tt, xi, 0.0) for tt in t]
                        if phi == 0.80:
                            grids = stress_grid_msgs(F, xi, 0.0, 100.0)
                    synthbag.write_bag(os.path.join(d, "run.bag"), velocity=list(zip(t, v)), pose=pose,
                                       grids=grids, surfaces=surfaces,
                                       scene_yaml="phi: %g\nintruder:\n  diameter: %g\n  mass: auto\nrun:\n  transient: 0\n" % (phi, D))
                    with open(os.path.join(d, "summary.json"), "w") as f:
                        json.dump(dict(complete=True, transient=0.0, drag_force=F, seed=seed, phi=phi,
                                       e_t=E_T, pair_types={"small-intruder": {"e_n": E_N}}), f)
        # an interrupted run must be ignored
        d = os.path.join(sweep, run_name(0.80, 0.03, D, 9))
        os.makedirs(d)
        with open(os.path.join(d, "summary.json"), "w") as f:
            json.dump(dict(complete=False, interrupted=True), f)
        # so must a complete run whose bag is damaged after its scene (before, its traceback ended the report)
        d = os.path.join(sweep, run_name(0.80, 0.03, D, 8))
        os.makedirs(d)
        synthbag.write_bag(os.path.join(d, "run.bag"), velocity=[(0.5 * i, 9.0) for i in range(1, 50)],
                           scene_yaml="phi: 0.8\nintruder:\n  diameter: %g\n" % D)
        synthbag.damage_record(os.path.join(d, "run.bag"))
        with open(os.path.join(d, "summary.json"), "w") as f:
            json.dump(dict(complete=True, transient=0.0, drag_force=0.03, seed=8, phi=0.80), f)
        # a second sweep holding two of the same runs again (as results/paper_drops
        # repeats seeds of results/paper): each must count once
        again = os.path.join(cls.tmp.name, "again")
        for seed in (1, 2):
            name = run_name(0.80, 0.04, D, seed)
            shutil.copytree(os.path.join(sweep, name), os.path.join(again, name))
        cls.out = os.path.join(cls.tmp.name, "out")
        # sensitivity.py's list of rows, copied into results.json as it is
        cls.sens_rows = [{"id": "reference", "theta0": 1.1, "F_Y_075": 0.017}, {"id": "pergrain", "theta0": None}]
        cls.sens = os.path.join(cls.tmp.name, "sensitivity.json")
        with open(cls.sens, "w") as f:
            json.dump(cls.sens_rows, f)
        report.main([sweep, again, "--out", cls.out, "--n-boot", "100", "--sensitivity", cls.sens])
        with open(os.path.join(cls.out, "results.json")) as f:
            cls.res = json.load(f)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_keys_and_shape(self):
        for k in ("yield_force", "theta0", "C_over_eq7", "sigma_xy_sim_over_airy", "sigma_xx_sim_over_airy",
                  "dyn_coeff_over_eq3", "drop_peak_large"):
            self.assertIn(k, self.res)
        for pk in ("0.75", "0.80"):
            self.assertIn("value", self.res["yield_force"][pk])
            self.assertIn("uncertainty", self.res["dyn_coeff_over_eq3"][pk])
        self.assertEqual(self.res["meta"]["n_runs"], 44)
        for fig in ("fig2_drag_law.png", "fig4_surface_stress.png", "fig5_stress_field.png",
                    "fig6_velocity.png", "fig7_velocity_drops.png"):
            self.assertTrue(os.path.getsize(os.path.join(self.out, fig)) > 1000, fig)

    def test_sensitivity_rows_are_copied_and_other_json_refused(self):
        self.assertEqual(self.res["sensitivity"], self.sens_rows)
        sweep = os.path.join(self.tmp.name, "synthetic")
        for bad in ({"rows": []}, [1, 2], "text"):
            path = os.path.join(self.tmp.name, "bad_sensitivity.json")
            with open(path, "w") as f:
                json.dump(bad, f)
            err = io.StringIO()
            with mock.patch("sys.stderr", err), self.assertRaises(SystemExit) as cm:
                report.main([sweep, "--out", os.path.join(self.tmp.name, "never"), "--sensitivity", path])
            self.assertEqual(cm.exception.code, 2)
            self.assertIn("is not a list of rows", err.getvalue())
            self.assertFalse(os.path.exists(os.path.join(self.tmp.name, "never")))

    def test_an_interrupted_report_leaves_out_as_it_was(self):
        # Ctrl-C after the drag-law figure is drawn, before the others: nothing in --out changes
        # (the figures and results.json are made aside and moved in at the end)
        from unittest import mock
        before = {n: os.stat(os.path.join(self.out, n)).st_mtime_ns for n in os.listdir(self.out)}
        with open(os.path.join(self.out, "results.json")) as f:
            text = f.read()
        sweep = os.path.join(self.tmp.name, "synthetic")
        with mock.patch.object(report, "fig_field", side_effect=KeyboardInterrupt):
            with self.assertRaises(KeyboardInterrupt):
                report.main([sweep, "--out", self.out, "--n-boot", "20"])
        self.assertEqual({n: os.stat(os.path.join(self.out, n)).st_mtime_ns for n in os.listdir(self.out)}, before)
        with open(os.path.join(self.out, "results.json")) as f:
            self.assertEqual(f.read(), text)

    def test_yield_force_and_dynamic_coefficient(self):
        for phi, pk in ((0.75, "0.75"), (0.80, "0.80")):
            e = self.res["yield_force"][pk]
            self.assertAlmostEqual(e["value"], F_Y[phi], delta=max(4 * e["uncertainty"], 5e-4))
            dyn = self.res["dyn_coeff_over_eq3"][pk]
            expect = A_FIT[phi] / drag_law.eq3_coefficient(phi, D, E_N, E_T)
            self.assertAlmostEqual(dyn["value"], expect, delta=0.05 * expect)
            self.assertEqual(dyn["e_t_source"], "summary e_t")

    def test_surface_stress(self):
        self.assertAlmostEqual(self.res["theta0"]["value"], THETA0, delta=0.03)
        self.assertAlmostEqual(self.res["C_over_eq7"]["value"], C_FACTOR, delta=0.05)
        self.assertGreater(self.res["theta0"]["uncertainty"], 0)

    def test_surface_force_balance_is_of_the_profile_as_measured(self):
        # the synthetic profiles are C_FACTOR x Eq. 7's Gaussian, whose force
        # balance is C_FACTOR; the smoothed profile's is exp(-0.4^2/4) = 0.96 of it
        pts = self.res["meta"]["details"]["surface"]
        self.assertTrue(pts)
        for p in pts:
            self.assertAlmostEqual(p["force_balance"], C_FACTOR, delta=0.02)

    def test_a_run_in_two_sweeps_counts_once(self):
        self.assertEqual(self.res["meta"]["details"]["drag"]["0.80"]["n"], [4] * 6)

    def test_drops_use_the_finest_velocity_rate_only(self):
        def run(seed, dt):
            rng = np.random.default_rng(seed)
            t, v = velocity_signal(0.02, rng, dt=dt)
            data = types.SimpleNamespace(vel_t=t, vel_x=v)
            return types.SimpleNamespace(phi=0.8, F=0.05, D=D, seed=seed, V=0.02, transient=0.0, data=data)
        runs = [run(1, 0.5), run(2, 0.5), run(3, 0.1), run(3, 0.1)]
        d = report.analyse_drops(runs, 1e-3, 20, np.random.default_rng(0), 10)
        self.assertEqual(d["n_runs"], 1)
        self.assertAlmostEqual(d["velocity_rate"], 10.0)

    def test_stress_field_ratios(self):
        self.assertAlmostEqual(self.res["sigma_xx_sim_over_airy"]["value"], XX_FACTOR, delta=0.1)
        self.assertAlmostEqual(self.res["sigma_xy_sim_over_airy"]["value"], XY_FACTOR, delta=0.05)
        self.assertAlmostEqual(self.res["sigma_xy_sim_over_airy"]["F_drag"], 0.016)

    def test_drop_peak(self):
        e = self.res["drop_peak_large"]
        self.assertAlmostEqual(math.log10(e["value"]), 0.0, delta=0.1)
        self.assertEqual(len(e["peaks"]), 2)
        self.assertAlmostEqual(math.log10(e["peaks"][0]), -3.0, delta=0.15)


if __name__ == "__main__":
    unittest.main()

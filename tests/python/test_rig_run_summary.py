"""scripts/rig_run.py's summary of the main job's bag: what was run (from
the bag's own scene record) and the load cell after the transient, on a
synthetic bag whose answers are known."""
import os
import tempfile
import unittest

import numpy as np

import _paths  # noqa: F401  (scripts/ on sys.path)
import rig_run
import synthbag


class Summary(unittest.TestCase):
    def test_scene_speed_and_load_cell(self):
        with tempfile.TemporaryDirectory() as tmp:
            bag = os.path.join(tmp, "run.bag")
            t = 0.5 * np.arange(1, 4001)  # 2000 t0 at 2 per t0
            vx = np.where(t < 300, 0.02 * t / 300, 0.02)  # a ramp, then steady at 0.02 d/t0
            fx = np.where(t < 300, -0.01, -0.035)  # the load cell: -F_drag once steady
            synthbag.write_bag(bag, velocity=list(zip(t, vx)), pose=[(ti, 0.02 * ti, 0.0) for ti in t],
                               wrench=[(ti, f, 0.0) for ti, f in zip(t, fx)],
                               scene_yaml="phi: 0.8\ndrag_force: 0.035\nseed: 3\ngrains:\n  n: 2000\n"
                                          "intruder:\n  diameter: 10.0\ndrive:\n  mode: force\noutput:\n  velocity_rate: 2.0\n")
            s = rig_run.summarise(bag, tmp, 1.0)
            self.assertTrue(os.path.isfile(s["plot"]))
        self.assertEqual(s["scene"], {"phi": 0.8, "drag_force": 0.035, "grains.n": 2000, "intruder.diameter": 10.0,
                                      "seed": 3, "drive.mode": "force"})
        self.assertAlmostEqual(s["mean_speed"], 0.02, places=6)
        self.assertGreaterEqual(s["transient"], 299.0)  # the ramp is left out (MSER-5)
        # the samples the mean is over, after the transient (the tool's summary counts the same)
        self.assertEqual(s["speed_samples"], int(np.sum(t >= s["transient"])))
        self.assertLess(s["speed_samples"], 4000)
        self.assertAlmostEqual(s["mean_load_cell_fx"], -0.035, places=12)
        self.assertEqual(s["messages"]["intruder/wrench"], 4000)
        self.assertEqual(s["speed_samples_missing"], 0)

    def test_samples_missing_are_counted(self):
        # samples every 0.5 t0 (output.velocity_rate 2) with 300 of them dropped in the middle
        with tempfile.TemporaryDirectory() as tmp:
            bag = os.path.join(tmp, "run.bag")
            t = 0.5 * np.arange(1, 1001)
            t = np.concatenate([t[:400], t[700:]])
            synthbag.write_bag(bag, velocity=[(ti, 0.01) for ti in t], pose=[(ti, 0.01 * ti, 0.0) for ti in t],
                               scene_yaml="phi: 0.8\noutput:\n  velocity_rate: 2.0\n")
            s = rig_run.summarise(bag, tmp, 1.0)
        self.assertEqual(s["speed_samples"], 700)
        self.assertEqual(s["speed_samples_missing"], 300)

    def test_the_scenes_run_transient_is_used(self):
        # run.transient 500 in the scene: the mean starts there, not at MSER-5's ~300
        with tempfile.TemporaryDirectory() as tmp:
            bag = os.path.join(tmp, "run.bag")
            t = 0.5 * np.arange(1, 4001)
            vx = np.where(t < 300, 0.02 * t / 300, 0.02)
            synthbag.write_bag(bag, velocity=list(zip(t, vx)), pose=[(ti, 0.02 * ti, 0.0) for ti in t],
                               scene_yaml="phi: 0.8\nrun:\n  transient: 500\n")
            s = rig_run.summarise(bag, tmp, 1.0)
        self.assertEqual(s["transient"], 500.0)

    def test_plot_is_written_whole_or_not_at_all(self):
        # a savefig that fails half-way leaves the earlier plot as it was, and no temporary file
        from unittest import mock
        import matplotlib
        matplotlib.use("Agg")
        from matplotlib.figure import Figure

        def cut(self, path, **kw):
            with open(path, "wb") as f:
                f.write(b"cut")
            raise OSError(28, "No space left on device")

        with tempfile.TemporaryDirectory() as tmp:
            bag = os.path.join(tmp, "run.bag")
            t = 0.5 * np.arange(1, 201)
            synthbag.write_bag(bag, velocity=[(ti, 0.01) for ti in t], pose=[(ti, 0.01 * ti, 0.0) for ti in t],
                               scene_yaml="phi: 0.8\n")
            png = os.path.join(tmp, "speed_force.png")
            with open(png, "wb") as f:
                f.write(b"earlier plot")
            with mock.patch.object(Figure, "savefig", cut), self.assertRaises(OSError):
                rig_run.summarise(bag, tmp, 1.0)
            with open(png, "rb") as f:
                self.assertEqual(f.read(), b"earlier plot")
            self.assertEqual(sorted(os.listdir(tmp)), ["run.bag", "speed_force.png"])


if __name__ == "__main__":
    unittest.main()

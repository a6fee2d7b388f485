import json
import os
import tempfile
import unittest

import numpy as np

import _paths  # noqa: F401
import synthbag
from analysis import bagio


class TestBagIO(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.path = os.path.join(self.tmp.name, "run.bag")

    def tearDown(self):
        self.tmp.cleanup()

    def test_roundtrip_all_topics(self):
        nx, ny = 4, 3
        vals = np.arange(nx * ny, dtype=float)
        grid = dict(t=50.0, origin_x=-2.0, origin_y=-1.5, cell_size=1.0, nx=nx, ny=ny, kernel_width=2.0,
                    averaging_window=50.0, samples=50, intruder_frame=False,
                    contact_xx=vals, contact_xy=2 * vals, contact_yx=2 * vals, contact_yy=3 * vals,
                    kinetic_xx=0.5 * np.ones(nx * ny), kinetic_xy=np.zeros(nx * ny),
                    kinetic_yx=np.zeros(nx * ny), kinetic_yy=np.zeros(nx * ny))
        th = np.linspace(-3, 3, 6)
        surf = dict(t=50.0, intruder_diameter=10.0, averaging_window=50.0, samples=50, theta=th, sigma_rr=th ** 2)
        synthbag.write_bag(self.path,
                           velocity=[(0.5 * i, 0.01 * i) for i in range(1, 11)][::-1],
                           pose=[(0.5 * i, 0.1 * i, -0.2) for i in range(1, 11)],
                           wrench=[(0.5, -0.01, 0.002)],
                           grids=[grid], surfaces=[surf],
                           scene_yaml="phi: 0.8\nintruder:\n  diameter: 10.0\n  mass: auto\n", ns="/rig/")
        run = bagio.read_bag(self.path)
        np.testing.assert_allclose(run.vel_t, 0.5 * np.arange(1, 11))   # sorted by stamp
        np.testing.assert_allclose(run.vel_x, 0.01 * np.arange(1, 11))
        np.testing.assert_allclose(run.pose_x, 0.1 * np.arange(1, 11))
        np.testing.assert_allclose(run.pose_y, -0.2)
        self.assertAlmostEqual(run.wrench_fx[0], -0.01)
        g = run.stress_grids[0]
        self.assertEqual(g.contact["xx"].shape, (ny, nx))
        self.assertEqual(g.contact["xx"][2, 1], 2 * nx + 1)   # row-major iy*nx + ix
        self.assertEqual(g.total("xx")[0, 0], 0.5)
        X, Y = g.cell_centres()
        self.assertAlmostEqual(X[0, 1], -0.5)
        self.assertAlmostEqual(Y[2, 0], 1.0)
        self.assertEqual(run.surface[0].samples, 50)
        np.testing.assert_allclose(run.surface[0].sigma_rr, th ** 2)
        sc = run.scene()
        self.assertEqual(bagio.scene_value(sc, "intruder.diameter"), 10.0)
        self.assertIsNone(bagio.scene_value(sc, "intruder.mass"))
        self.assertEqual(bagio.scene_value(sc, "box.aspect", 1.0), 1.0)

    def test_skip_grids_and_missing_topics(self):
        synthbag.write_bag(self.path, velocity=[(1.0, 0.1)])
        run = bagio.read_bag(self.path, stress_grids=False)
        self.assertEqual(run.vel_x.tolist(), [0.1])
        self.assertEqual(run.pose_t.size, 0)
        self.assertEqual(run.stress_grids, [])
        self.assertEqual(run.scene(), {})

    def test_summary_helpers(self):
        p = os.path.join(self.tmp.name, "summary.json")
        self.assertFalse(bagio.summary_complete(p))
        with open(p, "w") as f:
            f.write("{not json")
        self.assertFalse(bagio.summary_complete(p))
        with open(p, "w") as f:
            json.dump({"complete": False}, f)
        self.assertFalse(bagio.summary_complete(p))
        with open(p, "w") as f:
            json.dump({"complete": True, "pair_types": {"small-small": {"e_n": 0.8},
                                                       "small-intruder": {"e_n": 0.71},
                                                       "large-intruder": {"e_n": 0.74}}}, f)
        self.assertTrue(bagio.summary_complete(p))
        self.assertAlmostEqual(bagio.grain_intruder_en(bagio.load_summary(p)), 0.71)
        self.assertAlmostEqual(bagio.grain_intruder_en({"e_n": {"large-intruder": 0.6, "x": 0.1}}), 0.6)
        self.assertIsNone(bagio.grain_intruder_en({}))

    def test_bag_problem_reads_the_file_header_alone(self):
        # sweep.py's check of a complete run's bag: whole and indexed, or why not
        with tempfile.TemporaryDirectory() as d:
            good = os.path.join(d, "run.bag")
            synthbag.write_bag(good, velocity=[(0.5 * k, 0.01) for k in range(400)], scene_yaml="phi: 0.8\n")
            self.assertIsNone(bagio.bag_problem(good))
            self.assertIn("cannot be read", bagio.bag_problem(os.path.join(d, "none.bag")))
            cut = os.path.join(d, "cut.bag")
            with open(good, "rb") as f, open(cut, "wb") as g:
                g.write(f.read(2000))
            self.assertIn("is cut short", bagio.bag_problem(cut))
            junk = os.path.join(d, "junk.bag")
            with open(junk, "w") as f:
                f.write("not a bag at all")
            self.assertIn("not a rosbag 2.0 file", bagio.bag_problem(junk))
            self.assertIn("a folder", bagio.bag_problem(d))

    def test_a_summary_nested_too_deep_is_unreadable_not_a_crash(self):
        with tempfile.TemporaryDirectory() as d:
            deep = os.path.join(d, "summary.json")
            with open(deep, "w") as f:
                f.write("[" * 200000)
            self.assertIsNone(bagio.load_summary(deep))  # RecursionError was a traceback in every reader
            self.assertFalse(bagio.summary_complete(deep))

    def test_hostile_files_are_refused_not_read(self):
        """A FIFO would block the read and /dev/zero never end it: a summary
        that is not a regular file (or is huge) is None, a bag that is not one
        raises IOError naming it, at once."""
        fifo = os.path.join(self.tmp.name, "fifo")
        os.mkfifo(fifo)
        zero = os.path.join(self.tmp.name, "zero")
        os.symlink("/dev/zero", zero)
        huge = os.path.join(self.tmp.name, "huge.json")
        with open(huge, "w") as f:
            f.truncate(bagio.MAX_SUMMARY_BYTES + 1)
        for p in (fifo, zero, self.tmp.name, huge):
            self.assertIsNone(bagio.load_summary(p), p)
            self.assertFalse(bagio.summary_complete(p), p)
        for p, why in ((fifo, "is not a regular file"), (zero, "is not a regular file"),
                       (self.tmp.name, "is a folder"), (os.path.join(self.tmp.name, "none.bag"), "cannot be read")):
            with self.assertRaises(IOError) as e:
                bagio.read_bag(p)
            self.assertIn(why, str(e.exception))

    def test_files_that_are_not_bags_or_are_damaged_raise_ioerror_naming_them(self):
        """rosbag lets a decoding error (random bytes) or a format error (a
        record damaged behind a whole index) through unwrapped: read_bag says
        which file and what, as IOError, which report.py logs and skips."""
        noise = os.path.join(self.tmp.name, "noise.bag")
        with open(noise, "wb") as f:
            f.write(bytes(range(256)) * 64)
        with self.assertRaises(IOError) as e:
            bagio.read_bag(noise)
        self.assertIn(noise + " is not a readable rosbag", str(e.exception))
        synthbag.write_bag(self.path, velocity=[(0.5 * i, 0.01) for i in range(1, 50)],
                           scene_yaml="phi: 0.8\n")
        synthbag.damage_record(self.path)
        self.assertEqual(bagio.read_bag(self.path, topics=("scene",)).scene(), {"phi": 0.8})  # before the damage
        with self.assertRaises(IOError) as e:
            bagio.read_bag(self.path)
        self.assertIn(self.path + " is damaged: one of its records cannot be read", str(e.exception))


if __name__ == "__main__":
    unittest.main()

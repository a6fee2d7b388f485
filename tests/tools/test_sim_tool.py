#!/usr/bin/python3
"""End-to-end tests of the headless tool granular_drag_sim through its command
line: bad input is refused with a clear message, a short run writes a bag with
the rig's topics and a complete summary, and SIGINT/SIGTERM leave a bag that
`rosbag info` and the Python rosbag API read as is, with a summary marked
interrupted.  GD_SIM names the binary, GD_SOURCE the source tree."""
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import rosbag

SIM = os.environ.get("GD_SIM", "build/devel/lib/granular_drag/granular_drag_sim")
SRC = os.environ.get("GD_SOURCE", ".")
SCENE = os.path.join(SRC, "config", "paper_phi080.yaml")
SMALL = ["--set", "grains.n=300", "--set", "intruder.diameter=4"]
sys.path.insert(0, os.path.join(SRC, "scripts"))
from analysis import bagio, drag_law  # noqa: E402  (the offline analysis, for the statistics check)


def load(path):
    with open(path) as f:
        return json.load(f)


def run(args, timeout=120):
    return subprocess.run([SIM] + args, capture_output=True, text=True, timeout=timeout)


class BadInput(unittest.TestCase):
    def test_out_of_range_names_key_value_and_range(self):
        r = run(["--scene", SCENE, "--set", "phi=0.95"])
        self.assertEqual(r.returncode, 2)
        self.assertIn("phi = 0.95", r.stderr)
        self.assertIn("valid (0.05, 0.835]", r.stderr)

    def test_unknown_key_and_option(self):
        r = run(["--scene", SCENE, "--set", "grains.count=3"])
        self.assertEqual(r.returncode, 2)
        self.assertIn("unknown key 'grains.count'", r.stderr)
        r = run(["--frobnicate"])
        self.assertEqual(r.returncode, 2)
        self.assertIn("unknown option", r.stderr)

    def test_empty_or_missing_values_are_refused(self):
        # an empty path (--bag "$UNSET") would otherwise mean "no bag": refused before any work
        for opt in ("--bag", "--summary", "--checkpoint", "--scene"):
            r = run(["--scene", SCENE, opt, ""] if opt != "--scene" else ["--scene", ""])
            self.assertEqual(r.returncode, 2, opt)
            self.assertIn(opt + " needs a value, not an empty string", r.stderr)
        r = run(["--scene", SCENE, "--bag"])
        self.assertEqual(r.returncode, 2)
        self.assertIn("--bag needs a value", r.stderr)
        # an option where the value belongs wrote a bag named "--quiet"; "-" a file named "-"
        r = run(["--scene", SCENE, "--bag", "--quiet"])
        self.assertEqual(r.returncode, 2)
        self.assertIn("--bag needs a value, not the option '--quiet'", r.stderr)
        r = run(["--scene", SCENE, "--summary", "-"])
        self.assertEqual(r.returncode, 2)
        self.assertIn("--summary '-': standard input and output are not supported", r.stderr)
        # a run shorter than one step ran none and said "complete"
        r = run(["--scene", SCENE, "--time", "0.01"])
        self.assertEqual(r.returncode, 2)
        self.assertIn("run.time = 0.01 is below one step: at least dt = 0.0891043 t0", r.stderr)

    def test_checkpoint_every_needs_a_checkpoint_and_a_finite_time(self):
        r = run(["--scene", SCENE, "--checkpoint-every", "10"])  # would save nothing
        self.assertEqual(r.returncode, 2)
        self.assertIn("--checkpoint-every needs --checkpoint PATH", r.stderr)
        for bad in ("inf", "nan", "0", "-1"):
            r = run(["--scene", SCENE, "--checkpoint-every", bad, "--checkpoint", "x.ckpt"])
            self.assertEqual(r.returncode, 2, bad)
            self.assertIn("--checkpoint-every = '%s' is not valid" % bad, r.stderr)

    def test_missing_scene_file(self):
        r = run(["--scene", "/nonexistent.yaml"])
        self.assertEqual(r.returncode, 2)
        self.assertIn("cannot be read", r.stderr)

    def test_wrong_type_in_file(self):
        with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
            f.write("phi: lots\n")
        r = run(["--scene", f.name])
        os.unlink(f.name)
        self.assertEqual(r.returncode, 2)
        self.assertIn("phi = 'lots' is not a number", r.stderr)

    def test_seed_out_of_its_type_names_the_range(self):
        """A seed that is no uint64 is refused with the interval, not 'any'."""
        for bad in ("-5", "18446744073709551616", "1.0"):
            r = run(["--scene", SCENE, "--seed", bad])
            self.assertEqual(r.returncode, 2, bad)
            self.assertIn("seed = '%s' is not an unsigned integer: valid [0, 2^64 - 1]" % bad, r.stderr)


class ListKeys(unittest.TestCase):
    def test_list_keys_is_the_readme_table(self):
        """--list-keys (key, type, units, range, help with the default) and
        README.md's "Scene parameters" table give the same rows."""
        r = run(["--list-keys"])
        self.assertEqual(r.returncode, 0, r.stderr)
        listed = []
        for line in r.stdout.splitlines():
            key, typ, units, rng, help_ = line.split("\t")
            meaning, sep, default = help_.rpartition(" (default ")
            self.assertTrue(sep and default.endswith(")"), line)
            listed.append([key, typ, units, rng, default[:-1], meaning])
        with open(os.path.join(SRC, "README.md")) as f:
            lines = f.read().splitlines()
        i = lines.index("| key | type | units | range | default | meaning |")
        rows = []
        for line in lines[i + 2:]:
            if not line.startswith("|"):
                break
            cells = [c.strip().replace("\\|", "|") for c in line.strip("|").replace("\\|", "\0").split("|")]
            rows.append([c.replace("\0", "|") for c in cells])
        self.assertEqual(rows, listed)


class InTempDir(unittest.TestCase):
    """A test with its own folder for a bag and a summary, removed afterwards
    (a run can leave hundreds of MB: nothing stays in /tmp)."""

    prefix = "gd_sim_test_"

    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix=self.prefix)
        self.addCleanup(shutil.rmtree, self.dir, ignore_errors=True)
        self.bag = os.path.join(self.dir, "run.bag")
        self.summary = os.path.join(self.dir, "summary.json")


class Runs(InTempDir):
    def test_short_run_bag_and_summary(self):
        T = 200.0
        r = run(["--scene", SCENE] + SMALL + ["--time", str(T), "--drag-force", "0.05", "--set",
                 "output.stress_rate=0.05", "--bag", self.bag, "--summary", self.summary, "--quiet"])
        self.assertEqual(r.returncode, 0, r.stderr)
        s = load(self.summary)
        for k in ("mean_speed", "speed_stderr", "phi", "dt", "max_overlap", "energy_residual", "steps",
                  "wall_seconds", "particle_steps_per_second", "interrupted"):
            self.assertIn(k, s)
        self.assertFalse(s["interrupted"])
        self.assertTrue(s["complete"])
        self.assertAlmostEqual(s["phi"], 0.80, places=4)
        self.assertEqual(s["steps"], round(T / s["dt"]))
        self.assertLess(abs(s["energy_residual"]), 1e-3)
        self.assertGreater(s["mean_speed"], 0.0)
        with rosbag.Bag(self.bag) as b:
            info = b.get_type_and_topic_info().topics
            self.assertEqual(info["intruder/velocity"].msg_type, "geometry_msgs/TwistStamped")
            self.assertEqual(info["intruder/wrench"].msg_type, "geometry_msgs/WrenchStamped")
            self.assertEqual(info["intruder/pose"].msg_type, "geometry_msgs/PoseStamped")
            self.assertEqual(info["stress_grid"].msg_type, "granular_drag/StressGrid")
            self.assertEqual(info["surface_stress"].msg_type, "granular_drag/SurfaceStress")
            self.assertEqual(info["scene"].msg_type, "std_msgs/String")
            # velocity at 2 per t0, stress every 20 t0
            self.assertAlmostEqual(info["intruder/velocity"].message_count, 2 * T, delta=2)
            self.assertAlmostEqual(info["stress_grid"].message_count, T * 0.05, delta=1)
            last = None
            for _, m, t in b.read_messages(topics=["intruder/velocity"]):
                self.assertEqual(m.header.stamp, t)  # stamps are sim time
                if last is not None:
                    self.assertGreater(t, last)
                last = t
            self.assertAlmostEqual(last.to_sec(), T, delta=1.0)
            for _, m, _ in b.read_messages(topics=["stress_grid"]):
                self.assertEqual(len(m.contact_xx), m.nx * m.ny)
                self.assertGreater(m.samples, 0)
            scene = next(b.read_messages(topics=["scene"]))[1].data
            self.assertIn("phi: 0.8", scene)
            self.assertIn("n: 300", scene)

    def test_summary_statistics_are_the_analysis_statistics(self):
        """The summary's V, its error, transient and sample count, and the
        analysis' steady_speed on the bag's velocity series (the series the
        tool summarised): one estimator, so equal to 1e-12, with the
        transient detected (MSER-5) and given."""
        for extra in ([], ["--set", "run.transient=30"]):
            r = run(["--scene", SCENE] + SMALL + extra + ["--time", "150", "--drag-force", "0.05", "--bag", self.bag,
                     "--summary", self.summary, "--quiet"])
            self.assertEqual(r.returncode, 0, r.stderr)
            s = load(self.summary)
            data = bagio.read_bag(self.bag, stress_grids=False)
            setting = None if not extra else 30.0
            V, V_err, tr = drag_law.steady_speed(data.vel_t, data.vel_x, setting)
            self.assertGreater(data.vel_t.size, 200)
            for name, got, want in (("mean_speed", V, s["mean_speed"]), ("speed_stderr", V_err, s["speed_stderr"]),
                                    ("transient", tr, s["transient"])):
                self.assertLessEqual(abs(got - want), 1e-12 * max(1.0, abs(want)), "%s %s" % (extra, name))
            self.assertEqual(int(s["speed_samples"]), int((data.vel_t >= tr).sum()))
            if extra:
                self.assertTrue(30.0 <= s["transient"] < 31.0, s["transient"])  # the first sample at t >= 30

    def test_health_guard_stops_with_clear_error(self):
        # a violent drag against a tight overlap bound: the guard stops the
        # run (exit 4), says what and which particles, and the bag is intact
        r = run(["--scene", SCENE] + SMALL + ["--drag-force", "0.1", "--set", "health.max_overlap=0.02",
                 "--time", "500", "--bag", self.bag, "--summary", self.summary, "--quiet"])
        self.assertEqual(r.returncode, 4, r.stderr)
        self.assertIn("health: overlap", r.stderr)
        self.assertIn("between particles", r.stderr)
        s = load(self.summary)
        self.assertFalse(s["complete"])
        self.assertIn("health.max_overlap", s["error"])
        with rosbag.Bag(self.bag) as b:
            for _, m, _ in b.read_messages(topics=["intruder/velocity"]):
                self.assertTrue(all(map(math.isfinite, (m.twist.linear.x, m.twist.linear.y))))

    def test_checkpoint_resume_is_bit_identical(self):
        ck = os.path.join(self.dir, "state.ckpt")
        common = ["--drag-force", "0.05", "--quiet"]
        # one straight run of T, and the same split in two with a checkpoint
        T1 = 60.0
        r = run(["--scene", SCENE] + SMALL + common + ["--time", str(T1), "--checkpoint", ck,
                 "--summary", self.summary])
        self.assertEqual(r.returncode, 0, r.stderr)
        first = load(self.summary)
        dt, n1 = first["dt"], first["steps"]
        n_total = 2 * n1
        r = run(["--resume", ck, "--time", repr((n_total - n1) * dt), "--summary", self.summary, "--quiet"])
        self.assertEqual(r.returncode, 0, r.stderr)
        resumed = load(self.summary)
        self.assertEqual(resumed["step_count"], n_total)
        straight_summary = os.path.join(self.dir, "straight.json")
        r = run(["--scene", SCENE] + SMALL + common + ["--time", repr(n_total * dt), "--summary", straight_summary])
        self.assertEqual(r.returncode, 0, r.stderr)
        straight = load(straight_summary)
        self.assertEqual(straight["step_count"], n_total)
        self.assertEqual(resumed["state_hash"], straight["state_hash"])
        self.assertEqual(resumed["intruder_x"], straight["intruder_x"])
        # on another thread count (a bigger machine) the same bits
        r = run(["--resume", ck, "--time", repr((n_total - n1) * dt), "--set", "compute.threads=2",
                 "--summary", self.summary, "--quiet"])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(load(self.summary)["state_hash"], straight["state_hash"])
        # physics cannot change on resume; a damaged checkpoint is refused
        r = run(["--resume", ck, "--set", "phi=0.7"])
        self.assertEqual(r.returncode, 2)
        self.assertIn("only run.*, output.* and compute.*", r.stderr)
        with open(ck, "r+b") as f:
            f.seek(100)
            f.write(b"garbage")
        r = run(["--resume", ck])
        self.assertEqual(r.returncode, 2)
        self.assertIn("corrupt", r.stderr)

    def interrupt(self, sig):
        p = subprocess.Popen([SIM, "--scene", SCENE] + SMALL + ["--time", "1e6", "--bag", self.bag,
                             "--summary", self.summary, "--quiet"], stderr=subprocess.PIPE, text=True)
        time.sleep(3.0)
        p.send_signal(sig)
        _, err = p.communicate(timeout=60)
        self.assertEqual(p.returncode, 130, err)
        s = load(self.summary)
        self.assertTrue(s["interrupted"])
        self.assertFalse(s["complete"])
        self.assertGreater(s["steps"], 0)
        info = subprocess.run(["rosbag", "info", self.bag], capture_output=True, text=True, timeout=60)
        self.assertEqual(info.returncode, 0, info.stderr)
        self.assertNotIn("reindex", info.stdout + info.stderr)
        with rosbag.Bag(self.bag) as b:
            n = b.get_message_count(topic_filters=["intruder/velocity"])
            self.assertGreater(n, 0)
            self.assertEqual(n, sum(1 for _ in b.read_messages(topics=["intruder/velocity"])))

    def test_sigint_leaves_complete_bag(self):
        self.interrupt(signal.SIGINT)

    def test_sigterm_leaves_complete_bag(self):
        self.interrupt(signal.SIGTERM)


def limited(fsize):
    """preexec_fn: files the child writes may not grow past `fsize` bytes
    (RLIMIT_FSIZE), and SIGXFSZ is ignored (inherited through exec), so a
    write past it fails with EFBIG as on a full disk."""
    def pre():
        import resource
        resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    return pre


class DiskFull(InTempDir):
    """A full disk (simulated with RLIMIT_FSIZE) stops the run with a clear
    error and keeps what was written readable."""

    prefix = "gd_sim_full_"

    def test_full_disk_bag_stops_with_clear_error_and_readable_bag(self):
        limit = 4000000  # the run would write far more (stress grids every t0); headroom ~1.8 MB
        r = subprocess.run([SIM, "--scene", SCENE, "--quiet"] + SMALL +
                           ["--time", "2000", "--set", "output.stress_rate=1", "--bag", self.bag,
                            "--summary", self.summary],
                           capture_output=True, text=True, timeout=120, preexec_fn=limited(limit))
        # stopped with an error (exit 3: cannot write output), not killed by a signal
        self.assertEqual(r.returncode, 3, r.stderr)
        self.assertIn("disk full", r.stderr)
        # named by the file that is left (it named PATH.active, which close() had renamed)
        self.assertIn("closed and readable as '%s'" % self.bag, r.stderr)
        self.assertNotIn("terminate called", r.stderr)
        self.assertFalse(os.path.exists(self.bag + ".active"))
        self.assertLessEqual(os.path.getsize(self.bag), limit)
        # rosbag info reads it without reindexing; Python rosbag reads every message
        info = subprocess.run(["rosbag", "info", self.bag], capture_output=True, text=True, timeout=60)
        self.assertEqual(info.returncode, 0, info.stdout + info.stderr)
        self.assertNotIn("unindexed", info.stdout + info.stderr)
        with rosbag.Bag(self.bag) as b:
            n = b.get_message_count(topic_filters=["intruder/velocity"])
            self.assertGreater(n, 10)
            self.assertEqual(n, sum(1 for _ in b.read_messages(topics=["intruder/velocity"])))
            self.assertGreater(b.get_message_count(topic_filters=["stress_grid"]), 0)
        s = load(self.summary)
        self.assertFalse(s["complete"])
        self.assertIn("disk full", s["error"])

    def test_full_disk_summary_fails_cleanly(self):
        r = subprocess.run([SIM, "--scene", SCENE, "--quiet"] + SMALL + ["--time", "5", "--summary", self.summary],
                           capture_output=True, text=True, timeout=120, preexec_fn=limited(300))
        self.assertEqual(r.returncode, 3, r.stderr)
        self.assertIn("summary", r.stderr)
        self.assertIn("disk full", r.stderr)
        # no partial summary is left behind: neither the file nor its temporary
        self.assertFalse(os.path.exists(self.summary))
        self.assertFalse(os.path.exists(self.summary + ".tmp"))


class Hostile(InTempDir):
    """Issue 13: hangs end within their bound, crashes are clear errors with
    a documented exit code, late failures are found before packing."""

    prefix = "gd_sim_hostile_"

    def refused(self, args, code, *texts, timeout=60):
        r = run(args, timeout=timeout)
        self.assertEqual(r.returncode, code, r.stderr)
        for t in texts:
            self.assertIn(t, r.stderr)
        self.assertNotIn("terminate called", r.stderr)
        return r

    def test_directory_dev_zero_and_fifo_inputs(self):
        self.refused(["--scene", self.dir], 2, "a directory")
        self.refused(["--resume", self.dir], 2, "a directory")
        self.refused(["--resume", "/dev/zero"], 2, "character device")
        fifo = os.path.join(self.dir, "fifo")
        os.mkfifo(fifo)
        self.refused(["--resume", fifo], 2, "a FIFO", timeout=30)  # no writer: open() must not block
        self.refused(["--scene", fifo], 2, "a FIFO", timeout=30)

    def test_big_yaml_bomb_and_duplicates(self):
        big = os.path.join(self.dir, "big.yaml")
        with open(big, "w") as f:  # a 50 MB map
            line = "k%09d: 1\n"
            f.write("".join(line % k for k in range(50 * 2 ** 20 // 12)))
        self.refused(["--scene", big], 2, "larger than the limit of 16 MiB")
        bomb = os.path.join(self.dir, "bomb.yaml")
        with open(bomb, "w") as f:
            f.write('a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n')
            for c in "bcdefghi":
                f.write("%s: &%s [%s]\n" % (c, c, ",".join(["*" + chr(ord(c) - 1)] * 9)))
        self.refused(["--scene", bomb], 2, "aliases")
        dup = os.path.join(self.dir, "dup.yaml")
        with open(dup, "w") as f:
            f.write("phi: 0.8\ngrains:\n  n: 300\n  n: 400\n")
        self.refused(["--scene", dup], 2, "duplicate key 'grains.n'")

    def test_absurd_work_is_refused_unless_forced(self):
        for key in ("dt_fraction=1e-12", "dt_fraction=1e-300", "intruder.mass=1e-300"):
            r = self.refused(["--scene", SCENE, "--set", key], 2)
            self.assertTrue("particle-steps" in r.stderr or "out of range" in r.stderr or "dt_fraction" in r.stderr,
                            r.stderr)
        self.refused(["--scene", SCENE, "--set", "dt_fraction=1e-12"], 2, "particle-steps", "--force")

    def test_guard_bounds_follow_the_measurement(self):
        # F = 1 ran to exit 0 with overlaps of 0.43 d; now outside the range
        self.refused(["--scene", SCENE, "--drag-force", "1.0", "--time", "2000"], 2, "drag_force = 1",
                     "[-0.1, 0.1]")
        self.refused(["--scene", SCENE, "--set", "phi=0.84"], 2, "(0.05, 0.835]")
        # the documented maximum packs with the default packing settings
        r = run(["--scene", SCENE, "--set", "phi=0.835", "--time", "1", "--quiet", "--summary", self.summary],
                timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertLess(load(self.summary)["max_overlap"], 0.1)

    def test_outputs_checked_before_packing(self):
        base = ["--scene", SCENE] + SMALL + ["--time", "1e5"]
        for opt, path in (("--summary", "/proc/x.json"), ("--bag", "/nonexistent/dir/run.bag"),
                          ("--checkpoint", self.dir), ("--write-packing", "/proc/packing.txt")):
            r = self.refused(base + [opt, path], 3, path)
            self.assertNotIn("preparing packing", r.stderr)

    def test_an_output_never_overwrites_an_input_or_another_output(self):
        # each of these ran to exit 0 and left the scene, the bag or the checkpoint destroyed
        scene = os.path.join(self.dir, "scene.yaml")
        shutil.copy(SCENE, scene)
        with open(scene) as f:
            before = f.read()
        base = ["--scene", scene] + SMALL + ["--time", "2", "--quiet"]
        r = self.refused(base + ["--summary", scene], 2, "--summary '%s' is the file --scene reads" % scene)
        self.assertNotIn("preparing packing", r.stderr)
        same = os.path.join(self.dir, "same.out")
        self.refused(base + ["--summary", same, "--bag", same], 2, "--bag and --summary name one file")
        self.refused(base + ["--checkpoint", same, "--summary", os.path.join(self.dir, "x", "..", "same.out")], 2,
                     "--summary and --checkpoint name one file")
        with open(scene) as f:
            self.assertEqual(f.read(), before)
        self.assertEqual(sorted(os.listdir(self.dir)), ["scene.yaml"])

    def test_the_file_written_first_is_checked_before_the_run(self):
        # PATH.tmp (summary, checkpoint, packing) and a bag's PATH.active: a FIFO there hung the tool
        # after the run (SIGINT ignored), a folder failed only after the whole run, a FIFO at
        # .active aborted the tool (rosbag::BagIOException)
        for opt, name, staged, kind in (("--summary", "s.json", "s.json.tmp", "a FIFO"),
                                        ("--checkpoint", "c.ckpt", "c.ckpt.tmp", "a directory"),
                                        ("--write-packing", "p.txt", "p.txt.tmp", "a FIFO"),
                                        ("--bag", "b.bag", "b.bag.active", "a FIFO")):
            path, tmp = os.path.join(self.dir, name), os.path.join(self.dir, staged)
            os.mkfifo(tmp) if kind == "a FIFO" else os.mkdir(tmp)
            r = self.refused(["--scene", SCENE] + SMALL + ["--time", "2", "--quiet", opt, path], 3,
                                "'%s', where it is written first, exists and is %s" % (tmp, kind), timeout=60)
            self.assertNotIn("preparing packing", r.stderr)
            os.remove(tmp) if kind == "a FIFO" else os.rmdir(tmp)

    def test_staging_names_and_left_bags_are_not_overwritten(self):
        # an output named as another's staging file ran to exit 0 and lost the bag (the checkpoint
        # renamed over run.bag) or the packing file; a bag an earlier, killed run left was overwritten
        bag = os.path.join(self.dir, "q.bag")
        base = ["--scene", SCENE] + SMALL + ["--time", "2", "--quiet"]
        r = self.refused(base + ["--bag", bag, "--checkpoint", bag + ".active"], 2,
                         "--checkpoint '%s.active' is the file --bag is written to first" % bag)
        self.assertNotIn("preparing packing", r.stderr)
        ck = os.path.join(self.dir, "c.ck")
        self.refused(base + ["--write-packing", ck + ".tmp", "--checkpoint", ck], 2,
                     "--write-packing '%s.tmp' is the file --checkpoint is written to first" % ck)
        with open(bag + ".active", "w") as f:
            f.write("a bag a killed run left")
        self.refused(base + ["--bag", bag], 3, "'%s.active' exists, a bag an interrupted run left" % bag)
        with open(bag + ".active") as f:
            self.assertEqual(f.read(), "a bag a killed run left")

    def test_an_output_through_a_symbolic_link_is_written_at_its_target(self):
        # the temporary file was renamed over the link: the link became a file, its target untouched
        target = os.path.join(self.dir, "target.json")
        link = os.path.join(self.dir, "link.json")
        with open(target, "w") as f:
            f.write("{}")
        os.symlink("target.json", link)
        r = run(["--scene", SCENE] + SMALL + ["--time", "1", "--quiet", "--summary", link])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.islink(link))
        self.assertGreater(load(target)["steps"], 0)
        dangling = os.path.join(self.dir, "dangling.json")
        os.symlink("nowhere/x.json", dangling)
        self.refused(["--scene", SCENE] + SMALL + ["--time", "1", "--summary", dangling], 3,
                     "--summary '%s' is a symbolic link that leads to no file" % dangling)

    def test_a_rate_too_small_to_come_due_runs_and_stops(self):
        # a period beyond 2^64 steps (inside the keys' ranges) looped forever before the first step,
        # deaf to SIGINT
        r = run(["--scene", SCENE] + SMALL + ["--time", "1", "--quiet", "--summary", self.summary,
                 "--set", "output.velocity_rate=1e-300", "--set", "output.stress_rate=1e-19"], timeout=60)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(load(self.summary)["speed_samples"], 0)

    def test_a_scene_file_that_sets_no_key_is_warned_of(self):
        # empty, only comments, {}: every default runs, which a truncated file also looks like
        for i, text in enumerate(["", "# nothing here\n", "{}\n"]):
            path = os.path.join(self.dir, "empty%d.yaml" % i)
            with open(path, "w") as f:
                f.write(text)
            r = run(["--scene", path] + SMALL + ["--time", "1", "--quiet", "--summary", self.summary])
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("scene file %s sets no key" % path, r.stderr)
        r = run(["--scene", SCENE] + SMALL + ["--time", "1", "--quiet", "--summary", self.summary])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertNotIn("sets no key", r.stderr)

    def test_options_that_would_be_dropped_are_refused(self):
        self.refused([], 2, "no options given", "usage: granular_drag_sim")
        self.refused(["--scene", SCENE, "--scene", SCENE], 2, "--scene is given twice")
        self.refused(["--scene", SCENE, "--summary", "a.json", "--summary", "b.json"], 2, "--summary is given twice")
        self.refused(["--scene", SCENE, "--compress"], 2, "--compress needs --bag PATH")
        self.refused(["--scene", SCENE, "--time", "0x10"], 2, "run.time = '0x10' is not a decimal number")

    def test_value_options_given_twice_or_malformed_are_refused(self):
        # the first value was dropped without a word; --checkpoint-every read hex, blanks and denormals
        for opt, a, b in (("--time", "5", "10"), ("--drag-force", "0.01", "0.05"), ("--seed", "1", "2")):
            self.refused(["--scene", SCENE, opt, a, opt, b], 2, opt + " is given twice")
        ck = os.path.join(self.dir, "c.ck")
        for bad in ("0x10", " 5", "1e-310", "5x", "nan"):
            self.refused(["--scene", SCENE, "--checkpoint", ck, "--checkpoint-every", bad], 2,
                         "--checkpoint-every = '%s' is not valid" % bad)
        self.refused(["--scene", SCENE] + SMALL + ["--checkpoint", ck, "--checkpoint-every", "1e-300"], 2,
                     "shorter than one step")
        self.assertFalse(os.path.exists(ck))

    def test_unknown_keys_and_options_are_named_short_with_a_suggestion(self):
        self.refused(["--scene", SCENE, "--set", "grain.n=5"], 2, "did you mean grains.n?")
        r = self.refused(["--scene", SCENE, "--set", "k" * 100000 + "=1"], 2, "(100000 characters)")
        self.assertLess(len(r.stderr), 4000)
        r = self.refused(["--" + "k" * 100000], 2, "unknown option", "(100002 characters)")
        self.assertLess(len(r.stderr), 6000)

    def test_a_staging_name_too_long_is_refused_before_the_run(self):
        # the name fits, PATH.tmp does not: the whole run was done, then its checkpoint lost
        ck = os.path.join(self.dir, "a" * 252)
        self.refused(["--scene", SCENE] + SMALL + ["--time", "200", "--checkpoint", ck, "--summary", self.summary],
                     3, "where it is written first")
        self.assertEqual(os.listdir(self.dir), [])  # nothing ran: no summary either

    def test_the_summary_seed_is_exact_and_stdout_is_checked(self):
        r = run(["--scene", SCENE] + SMALL + ["--seed", "9007199254740993", "--time", "1", "--quiet", "--summary",
                 self.summary])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(load(self.summary)["seed"], 9007199254740993)  # a double rounded it to ...992
        with open("/dev/full", "w") as full:
            for opt in ("--print-scene", "--list-keys"):
                p = subprocess.run([SIM, "--scene", SCENE, opt], stdout=full, stderr=subprocess.PIPE, text=True,
                                   timeout=60)
                self.assertEqual(p.returncode, 3, opt)
                self.assertIn("to stdout failed", p.stderr)

    def test_a_drag_force_the_drive_mode_ignores_is_warned_of(self):
        r = run(["--scene", SCENE] + SMALL + ["--set", "drive.mode=velocity", "--set", "drive.velocity=0.01",
                 "--drag-force", "0.09", "--time", "1", "--quiet"])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("--drag-force 0.09 has no effect with drive.mode = velocity", r.stderr)

    def test_the_stress_grid_counts_in_the_work_limit(self):
        # a kernel of 20 d on cells of 0.1 d (both inside their ranges): each snapshot spreads every term
        # over 1202 x 1202 nodes, ~25 s a step deaf to Ctrl-C, and the work check counted the steps only
        big = ["--set", "grains.n=20000", "--set", "output.stress_rate=10", "--set", "output.stress_sample_rate=11",
               "--set", "output.stress_cell=0.1", "--set", "output.kernel_width=20", "--time", "200"]
        self.refused(["--scene", SCENE] + big + ["--bag", self.bag], 2, "for the stress grid", "output.kernel_width")
        self.assertFalse(os.path.exists(self.bag + ".active"))

    def test_intruder_samples_count_in_the_memory_estimate(self):
        # 5.5e9 samples kept for the summary (~260 GB): refused, naming them, not grown until the machine swaps
        self.refused(["--scene", SCENE, "--set", "grains.n=100", "--set", "intruder.diameter=2",
                      "--set", "output.velocity_rate=11", "--time", "5e8"], 2, "intruder samples",
                     "output.velocity_rate")

    def test_transient_counts_from_the_resume(self):
        # run.transient on --resume: from the checkpoint's time, as run.time is (it was compared with
        # absolute times: every value below the checkpoint's time was a no-op)
        ck = os.path.join(self.dir, "state.ckpt")
        r = run(["--scene", SCENE] + SMALL + ["--drag-force", "0.05", "--time", "40", "--quiet", "--checkpoint", ck])
        self.assertEqual(r.returncode, 0, r.stderr)
        seen = {}
        for tr in ("0", "20"):
            r = run(["--resume", ck, "--time", "40", "--set", "run.transient=" + tr, "--quiet", "--summary",
                     self.summary])
            self.assertEqual(r.returncode, 0, r.stderr)
            seen[tr] = load(self.summary)
        self.assertAlmostEqual(seen["0"]["transient"], 40.0, delta=1.0)
        self.assertAlmostEqual(seen["20"]["transient"], 60.0, delta=1.0)
        self.assertGreater(seen["0"]["speed_samples"], seen["20"]["speed_samples"])

    def test_e_t_runs_on_one_thread(self):
        # the summary's e_t (two-particle runs) took the scene's compute.threads: 1024 threads made it
        # 44 s after a run of 0.35 s, deaf to Ctrl-C; its value is the same for any thread count
        one = os.path.join(self.dir, "one.json")
        r = run(["--scene", SCENE] + SMALL + ["--time", "1", "--quiet", "--summary", one])
        self.assertEqual(r.returncode, 0, r.stderr)
        r = run(["--scene", SCENE] + SMALL + ["--time", "1", "--quiet", "--set", "compute.threads=256",
                 "--summary", self.summary], timeout=600)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(load(self.summary)["e_t"], load(one)["e_t"])

    def test_failed_checkpoint_is_exit_3_and_leaves_no_tmp(self):
        ck = os.path.join(self.dir, "state.ckpt")
        r = subprocess.run([SIM, "--scene", SCENE, "--quiet"] + SMALL + ["--time", "2", "--checkpoint", ck,
                            "--summary", self.summary], capture_output=True, text=True, timeout=120,
                           preexec_fn=limited(20000))
        self.assertEqual(r.returncode, 3, r.stderr)
        self.assertIn("checkpoint", r.stderr)
        self.assertEqual(sorted(os.listdir(self.dir)), ["summary.json"])  # no checkpoint, no .tmp
        s = load(self.summary)
        self.assertFalse(s["complete"])
        self.assertIn("checkpoint", s["error"])

    def test_unwritable_summary_at_the_end_goes_to_stdout(self):
        r = subprocess.run([SIM, "--scene", SCENE, "--quiet"] + SMALL + ["--time", "5", "--summary", self.summary],
                           capture_output=True, text=True, timeout=120, preexec_fn=limited(300))
        self.assertEqual(r.returncode, 3, r.stderr)
        self.assertIn("the summary is on stdout", r.stderr)
        s = json.loads(r.stdout)
        self.assertGreater(s["steps"], 0)

    def test_non_utf8_path_keeps_summary_json_valid(self):
        d = os.path.join(os.fsencode(self.dir), b"bad\xffname")
        os.mkdir(d)
        summary = os.path.join(os.fsencode(self.dir), b"summary.json")
        r = subprocess.run([os.fsencode(SIM), b"--scene", os.fsencode(SCENE), b"--quiet"] +
                           [os.fsencode(a) for a in SMALL] +
                           [b"--time", b"200", b"--set", b"output.stress_rate=1", b"--bag", os.path.join(d, b"r.bag"),
                            b"--summary", summary], capture_output=True, timeout=120, preexec_fn=limited(3000000))
        self.assertEqual(r.returncode, 3, r.stderr)
        with open(summary, "rb") as f:
            s = json.loads(f.read().decode("utf-8"))
        self.assertIn("bad\\xffname", s["error"])

    def wait_for(self, pred, limit):
        t0 = time.monotonic()
        while not pred():
            if time.monotonic() - t0 > limit:
                self.fail("condition not met in %.0f s" % limit)
            time.sleep(0.05)

    def stop_by(self, p, sig):
        """Sends `sig`; the tool must exit 130, saying where it stopped.  How
        soon is printed for the log, not asserted (a wall-clock bound flakes
        on a loaded machine; the target is 0.5 s, measured by
        scripts/stability/packing_interrupt.py: docs/STABILITY.md).  Each
        caller's run would last far past the 60 s hang guard, or end with
        another message, if the signal were not heard where it is sent."""
        t0 = time.monotonic()
        p.send_signal(sig)
        _, err = p.communicate(timeout=60)
        print("%s: exit %.3f s after the signal (for the log only)" % (self.id(), time.monotonic() - t0))
        self.assertEqual(p.returncode, 130, err)
        return err

    def test_sigint_with_sparse_outputs_is_prompt(self):
        p = subprocess.Popen([SIM, "--scene", SCENE] + SMALL +
                             ["--set", "output.velocity_rate=1e-5", "--set", "output.stress_rate=0", "--time", "1e6",
                              "--bag", self.bag, "--summary", self.summary, "--quiet"],
                             stderr=subprocess.PIPE, text=True)
        time.sleep(3.0)
        self.stop_by(p, signal.SIGINT)
        self.assertTrue(load(self.summary)["interrupted"])

    def test_sigint_during_the_summarys_e_t_is_heard_and_the_run_stays_complete(self):
        # e_t's 16 two-grain collisions after the run (~10 s at dt = 2e-6 t_c) did not poll for a stop
        p = subprocess.Popen([SIM, "--scene", SCENE] + SMALL +
                             ["--set", "dt_fraction=2e-6", "--time", "1e-4", "--summary", self.summary],
                             stderr=subprocess.PIPE, text=True)
        # the summary's e_t begins once the steps are done: the progress line says "100.0%"
        seen = ""
        while "100.0%" not in seen:
            line = p.stderr.readline()
            self.assertTrue(line, "the tool ended before its run was done: " + seen)
            seen += line
        time.sleep(0.5)
        self.stop_by(p, signal.SIGINT)
        s = load(self.summary)
        self.assertTrue(s["interrupted"])
        self.assertTrue(s["complete"], s)  # every step ran
        self.assertIsNone(s["e_t"])

    def test_sigterm_during_packing_is_prompt_and_packing_talks(self):
        p = subprocess.Popen([SIM, "--scene", SCENE, "--set", "grains.n=200000", "--time", "1"],
                             stderr=subprocess.PIPE, text=True)
        time.sleep(5.0)
        err = self.stop_by(p, signal.SIGTERM)
        self.assertIn("packing: stage", err)
        self.assertIn("interrupted while packing", err)

    def test_sigint_while_loading_a_large_checkpoint_is_prompt(self):
        """A bed of 2e7 grains is a 3.6 GB checkpoint, tens of seconds to
        load: Ctrl-C stops the load (before, it was heard only after the
        whole file had been read and summed).  The file: a real checkpoint
        made 1 GiB long by a sparse tail, whose checksum fails at the end."""
        ck = os.path.join(self.dir, "big.ckpt")
        r = run(["--scene", SCENE] + SMALL + ["--time", "1", "--checkpoint", ck, "--quiet"])
        self.assertEqual(r.returncode, 0, r.stderr)
        os.truncate(ck, 1 << 30)
        p = subprocess.Popen([SIM, "--resume", ck, "--time", "1"], stderr=subprocess.PIPE, text=True)
        self.assertIn("loading checkpoint " + ck, p.stderr.readline())  # printed as the load starts
        err = self.stop_by(p, signal.SIGINT)
        self.assertIn("interrupted while loading the checkpoint: nothing was simulated or written", err)

    def test_sigkill_bag_is_recovered_by_reindex(self):
        p = subprocess.Popen([SIM, "--scene", SCENE] + SMALL + ["--time", "1e6", "--set", "output.stress_rate=0.5",
                             "--bag", self.bag, "--quiet"], stderr=subprocess.DEVNULL)
        active = self.bag + ".active"
        # a few kill-safe chunks: the recorder closes one at least every 2 s
        self.wait_for(lambda: os.path.exists(active) and os.path.getsize(active) > 200000, 60)
        time.sleep(2.5)
        p.kill()
        p.wait(timeout=30)
        self.assertFalse(os.path.exists(self.bag))  # never a final name on an unindexed bag
        r = subprocess.run(["rosbag", "reindex", active], capture_output=True, text=True, timeout=120,
                           cwd=self.dir)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        os.rename(active, self.bag)
        with rosbag.Bag(self.bag) as b:
            self.assertGreater(b.get_message_count(topic_filters=["intruder/velocity"]), 10)


if __name__ == "__main__":
    unittest.main(verbosity=2)

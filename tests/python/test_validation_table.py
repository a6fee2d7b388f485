import json
import os
import re
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "analysis"))
import validation_table  # noqa: E402


class ValidationTable(unittest.TestCase):
    def test_rows_compare_within_two_sigma(self):
        res = {"theta0": {"value": 1.15, "uncertainty": 0.03, "paper": 1.1},
               "C_over_eq7": {"value": 1.5, "uncertainty": 0.1, "paper": 1.0},
               "yield_force": {"0.75": {"value": None, "uncertainty": None, "paper": 0.011, "note": "all moving"}}}
        t = validation_table.table(res)
        theta = [l for l in t.splitlines() if l.startswith("| theta0")][0]
        self.assertTrue(theta.endswith("| yes |"), theta)
        c = [l for l in t.splitlines() if l.startswith("| C /")][0]
        self.assertTrue(c.endswith("| no |"), c)
        self.assertIn("n/a (all moving)", t)
        self.assertIn("| yield force F_Y at phi = 0.80 [kn d] | - | not computed |", t)  # a part the entry lacks
        # a quantity whose entry is absent (an older report.py): no row, its key named after the table
        self.assertNotIn("load-induced", t)
        self.assertIn("Not in these results (their report.py predates them): `yield_force_rest`", t)
        self.assertIn("`theta0_load`", t)
        self.assertNotIn("`theta0`", t)
        full = dict(res, **{k.split("/")[0]: {} for k, _ in validation_table.ROWS})
        self.assertNotIn("Not in these results", validation_table.table(full))

    def test_the_docs_tables_are_what_their_commands_give(self):
        """Each `validation_table.py RESULTS --doc docs/VALIDATION.md --name N`
        that docs/VALIDATION.md shows for a committed results.json gives the
        table the doc holds, to the letter."""
        root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
        with open(os.path.join(root, "docs", "VALIDATION.md")) as f:
            doc = f.read()
        cmds = re.findall(re.escape("validation_table.py ") + r"(\S+)" + re.escape(" --doc docs/VALIDATION.md")
                          + r" --name (\w+)", doc)
        committed = [(r, n) for r, n in cmds if os.path.isfile(os.path.join(root, r))]
        self.assertGreaterEqual(len(committed), 3, cmds)  # paper, full, reduced
        for results, name in committed:
            with open(os.path.join(root, results)) as f:
                res = json.load(f)
            m = re.search(r"<!-- results:%s:begin -->\n(.*?)\n<!-- results:%s:end -->" % (name, name), doc, re.S)
            self.assertIsNotNone(m, name)
            want = validation_table.sensitivity_table(res) if isinstance(res, list) else validation_table.table(res)
            self.assertEqual(m.group(1), want, "%s: rerun the command for --name %s" % (results, name))
        # the sensitivity table's sensitivity.json is not committed; report.py
        # --sensitivity keeps a copy of it in the paper's results.json
        with open(os.path.join(root, "docs", "validation", "results.json")) as f:
            rows = json.load(f)["sensitivity"]
        m = re.search(r"<!-- results:sensitivity:begin -->\n(.*?)\n<!-- results:sensitivity:end -->", doc, re.S)
        self.assertEqual(m.group(1), validation_table.sensitivity_table(rows))

    def test_sensitivity_rows(self):
        rows = [{"choice": "c", "value": "v", "F_Y_075": 0.012, "F_Y_075_err": 0.002, "F_Y_080": None,
                 "bracket_080": [None, 0.01], "F_Y_stopping_075": None, "bracket_stopping_075": [0.03, None],
                 "theta0": 3.11},
                {"choice": "d", "value": "w", "theta0": 0.6, "theta0_err": 0.01}]
        t = validation_table.sensitivity_table(rows).splitlines()
        self.assertEqual(len(t), 5)  # header, rule, the paper's row, two rows
        self.assertIn("0.012 +- 0.002 / < 0.01", t[3])  # moving at every grid force
        self.assertIn("> 0.03 / -", t[3])  # stuck at every grid force
        self.assertIn("fit failed", t[3])
        self.assertIn("0.6 +- 0.01", t[4])

    def test_malformed_results_stop_with_the_key_not_a_traceback(self):
        import subprocess
        cases = [("[1, 2]", "row 0 is 1, expected an object"),
                 ('{"theta0": {"value": "x", "paper": 1.1, "uncertainty": 1}}',
                  'theta0.value is "x", expected a number or null'),
                 ('{"yield_force": {"0.75": {"value": 0.01, "paper": [1]}}}',
                  "yield_force.0.75.paper is [1], expected a number or null"),
                 ('[{"theta0": "abc"}]', 'row 0: theta0 is "abc", expected a number or null'),
                 ('[{"F_Y_075": null, "bracket_075": "x"}]', 'row 0: bracket_075 is "x", expected a list'),
                 ('[{"F_Y_080": true}]', "row 0: F_Y_080 is true, expected a number or null")]
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "r.json")
            for text, said in cases:
                with open(path, "w") as f:
                    f.write(text)
                r = subprocess.run([sys.executable, validation_table.__file__, path], capture_output=True, text=True,
                                   timeout=60)
                self.assertEqual(r.returncode, 2, r.stderr)
                self.assertNotIn("Traceback", r.stderr)
                self.assertIn("validation_table.py: error: results '%s' is not report.py's results.json nor "
                              "sensitivity.py's list: %s" % (path, said), r.stderr)

    def test_splices_between_markers(self):
        with tempfile.NamedTemporaryFile("w", suffix=".md", delete=False) as f:
            f.write("head\n<!-- results:x:begin -->\nold\n<!-- results:x:end -->\ntail\n")
        res_path = f.name + ".json"
        with open(res_path, "w") as g:
            g.write('{"theta0": {"value": 1.0, "uncertainty": 0.1, "paper": 1.1}}')
        sys.argv = ["validation_table.py", res_path, "--doc", f.name, "--name", "x"]
        validation_table.main()
        with open(f.name) as g:
            doc = g.read()
        self.assertNotIn("old", doc)
        self.assertIn("| theta0", doc)
        self.assertTrue(doc.startswith("head\n") and doc.endswith("tail\n"))
        os.unlink(f.name)
        os.unlink(res_path)


if __name__ == "__main__":
    unittest.main()

"""Every document a file of the repository cites (docs/<name>.md, docs/<name>.png,
...) exists in the repository (issue 10, item 9)."""
import os
import re
import subprocess
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CITE = re.compile(r"\bdocs/[A-Za-z0-9_./-]*[A-Za-z0-9_]")
# Cited by files this branch does not own, and written (or the citation fixed)
# by the branch that owns them; empty once issue 10 is merged.
PENDING = {
}


def tracked_files():
    try:
        out = subprocess.run(["git", "-C", ROOT, "ls-files", "-co", "--exclude-standard"], capture_output=True,
                             text=True, check=True).stdout.split("\n")
    except (OSError, subprocess.CalledProcessError):  # no git (a source tarball): walk the tree
        out = [os.path.relpath(os.path.join(d, f), ROOT) for d, dirs, fs in os.walk(ROOT)
               for f in fs if not d.startswith(os.path.join(ROOT, "build"))]
    return [f for f in out if f and not f.startswith(("build", "docs/stability/")) and not f.endswith(
        (".png", ".json", ".jsonl", ".bag", ".ckpt")) and "steady_state_cases" not in f]


class TestDocReferences(unittest.TestCase):
    def test_cited_docs_exist(self):
        missing = {}
        for f in tracked_files():
            try:
                with open(os.path.join(ROOT, f), encoding="utf-8") as fh:
                    text = fh.read()
            except (UnicodeDecodeError, OSError):
                continue
            for m in CITE.finditer(text):
                p = m.group(0).rstrip(".")
                if os.path.exists(os.path.join(ROOT, p)) or p in PENDING:
                    continue
                missing.setdefault(p, []).append(f)
        self.assertEqual(missing, {}, "cited but not in the repository")

    def test_physics_sections_cited_by_the_code_exist(self):
        with open(os.path.join(ROOT, "docs", "physics.md")) as f:
            heads = {line[3:].strip() for line in f if line.startswith("## ")}
        for name in ("Units", "Linear spring-dashpot facts", "Equation of motion (Eq. 1)", "Contact law",
                     "Stress and coarse-graining (Eq. 4)", "Radial stress on the intruder (Eq. 5-9)",
                     "Airy stress function (Eq. 10, 11)", "Drag law (Eq. 2, 3)", "Velocity drops (Eq. 12)"):
            self.assertIn(name, heads)


if __name__ == "__main__":
    unittest.main()

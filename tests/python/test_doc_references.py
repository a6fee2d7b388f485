"""Every document a file of the repository cites (docs/<name>.md, docs/<name>.png,
...) exists in the repository (issue 10, item 9)."""
import os
import re
import subprocess
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CITE = re.compile(r"\bdocs/[A-Za-z0-9_./-]*[A-Za-z0-9_]")
SOURCE = re.compile(r"(?<![\w./-])(?:src|include|tests|scripts|bench|launch|config|cfg|msg|srv|action|examples"
                    r"|python|rviz)/[A-Za-z0-9_./-]*[A-Za-z0-9_]")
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

    def test_source_paths_in_the_documents_exist(self):
        """A repository path that README.md or a docs/*.md names (src/...,
        include/..., tests/..., scripts/..., bench/..., config/..., ...) is
        a file or folder of the repository, or the start of one's name
        (config/paper_phi0 for paper_phi075 and paper_phi080)."""
        files = [os.path.relpath(os.path.join(r, f), ROOT) for r, dirs, fs in os.walk(ROOT)
                 if not os.path.relpath(r, ROOT).startswith(("build", ".git")) for f in fs]
        docs = ["README.md"] + ["docs/" + f for f in sorted(os.listdir(os.path.join(ROOT, "docs")))
                                if f.endswith(".md")]
        missing = {}
        for d in docs:
            with open(os.path.join(ROOT, d), encoding="utf-8") as fh:
                text = fh.read()
            for m in SOURCE.finditer(text):
                p = m.group(0).rstrip(".")
                if os.path.exists(os.path.join(ROOT, p)) or any(f.startswith(p) for f in files):
                    continue
                missing.setdefault(p, []).append(d)
        self.assertEqual(missing, {}, "named in a document but not in the repository")

    def test_launch_arguments_are_the_readme_table(self):
        """README's "drag.launch arguments" table names every argument a user
        can set in launch/drag.launch (those with a default), and no other."""
        import xml.etree.ElementTree as ET
        root = ET.parse(os.path.join(ROOT, "launch", "drag.launch")).getroot()
        settable = {a.get("name") for a in root.iter("arg") if "value" not in a.attrib}
        self.assertEqual(readme_names("drag.launch arguments"), settable)

    def test_reconfigure_parameters_are_the_readme_table(self):
        """README's dynamic_reconfigure table is cfg/Rig.cfg's parameters."""
        with open(os.path.join(ROOT, "cfg", "Rig.cfg")) as f:
            cfg = set(re.findall(r'gen\.add\("([^"]+)"', f.read()))
        self.assertEqual(readme_names("Run-time parameters (dynamic_reconfigure)"), cfg)


def readme_names(heading):
    """The `names` in the first column of the table under README's `#### heading`."""
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        lines = f.read().split("\n")
    names = set()
    for line in lines[lines.index("#### " + heading) + 1:]:
        if line.startswith("#### "):
            break
        if line.startswith("| `"):
            names |= set(re.findall(r"`([^`]+)`", line.strip("|").split("|")[0]))
    return names


if __name__ == "__main__":
    unittest.main()

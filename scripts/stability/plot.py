#!/usr/bin/python3
"""Plot the stability map from results/stability/*.jsonl (stability.py) into
docs/stability_map.png: dt_fraction against stiffness (kn, kt = kn) and
against drag speed, and the dashpot map (dt eta / m_eff).

    scripts/stability/plot.py [RESULTS [OUT]]

RESULTS must hold at least one of the groups' files (GROUPS below) with a
record in it; otherwise nothing is drawn and OUT is left as it is.  OUT is
written whole or not at all (a temporary file renamed over it)."""
import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(HERE))
from analysis import checks  # noqa: E402

GROUPS = ("dt_kn", "dt_fine", "dt_speed", "dashpot")  # the files this map reads
ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("results", nargs="?", default=os.path.join(ROOT, "results", "stability"),
                help="folder of stability.py's <group>.jsonl (default: results/stability)")
ap.add_argument("out", nargs="?", default=os.path.join(ROOT, "docs", "stability_map.png"),
                help="the PNG to write (default: docs/stability_map.png)")
args = ap.parse_args()
RES = checks.folder_in(ap, args.results, "results folder")
OUT = checks.file_out(ap, args.out, "output")
for g in GROUPS:
    f = os.path.join(RES, g + ".jsonl")
    if os.path.lexists(f):
        checks.file_in(ap, f, "results file")

import matplotlib  # noqa: E402
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STYLE = {  # outcome -> marker, colour, label
    "ok": ("o", "tab:green", "completed, |residual| < 1e-2"),
    "inaccurate": ("s", "tab:orange", "completed, residual >= 1e-2"),
    "energy": ("X", "tab:red", "health stop: energy"),
    "overlap": ("^", "tab:purple", "health stop: overlap"),
    "refused": ("x", "black", "refused (exit 2)"),
}


def load(group):
    path = os.path.join(RES, group + ".jsonl")
    if not os.path.exists(path):
        return []
    rows = []
    with open(path) as f:
        for k, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                rows.append(json.loads(line))
            except ValueError as e:
                ap.error("results file '%s', line %d, is not a JSON record (%s)" % (path, k, e))
    return rows


if not any(load(g) for g in GROUPS):
    ap.error("results folder '%s' has no records of %s (run scripts/stability/stability.py first); "
             "'%s' is left as it is" % (RES, ", ".join(g + ".jsonl" for g in GROUPS), OUT))


def cls(r):
    if r["outcome"] == "refused":
        return "refused"
    if r["outcome"] == "health":
        return "overlap" if "overlap" in r.get("message", "") else "energy"
    res = r.get("energy_residual")
    return "ok" if res is not None and abs(res) < 1e-2 else "inaccurate"


def scatter(ax, rows, xkey, ykey="dt_fraction"):
    seen = set()
    for r in rows:
        c = cls(r)
        m, col, lab = STYLE[c]
        ax.scatter(float(r["sets"][xkey]), float(r["sets"][ykey]), marker=m, c=col, s=60,
                   label=lab if c not in seen else None)
        seen.add(c)


fig, axs = plt.subplots(1, 3, figsize=(16, 5))
ax = axs[0]
scatter(ax, load("dt_kn") + [r for r in load("dt_fine") if "drag_force" in r["sets"] and r["sets"]["drag_force"] == 0.025
                             for _ in [r["sets"].setdefault("contact.kn", 1)]], "contact.kn")
ax.set_xscale("log")
ax.set_xlabel("contact.kn (= contact.kt) [relative to kn = 1]")
ax.set_ylabel("dt_fraction (dt / t_c,min)")
ax.axhline(0.1, ls="--", c="grey")
ax.text(0.012, 0.105, "proposed limit 0.1", color="grey")
ax.set_title("dt vs stiffness (force mode, F = 0.025, 10^4 steps)")
ax.legend(fontsize=7, loc="upper right")

ax = axs[1]
scatter(ax, load("dt_speed") + [r for r in load("dt_fine") if "drive.velocity" in r["sets"]], "drive.velocity")
ax.set_xscale("log")
ax.set_xlabel("drive.velocity [d/t0] (velocity mode)")
ax.set_ylabel("dt_fraction")
ax.axhline(0.1, ls="--", c="grey")
ax.axvline(0.2, ls=":", c="grey")
ax.set_title("dt vs drag speed (10^4 steps; overlap guard 0.5 d)")
ax.legend(fontsize=7, loc="upper left")

ax = axs[2]
# x: dt * eta / m_ss with eta = the dashpot given (eta_t) or derived from e_n (limit in the refusal message)
rows = load("dashpot")
seen = set()
for r in rows:
    dt = r.get("dt")
    if "contact.eta_t" in r["sets"]:
        eta = float(r["sets"]["contact.eta_t"])
        y = 1
    else:
        y = 0
        eta = None
        for q in rows:  # eta_n from any refusal of the same e_n ("limit m_eff/(2 eta_n) = L")
            if q["sets"].get("contact.e_n") == r["sets"]["contact.e_n"] and "limit" in q.get("message", ""):
                eta = 0.25 / float(q["message"].split("= ")[-1].split(":")[0])
        if eta is None:
            continue
    if dt is None:
        m = r.get("message", "")
        dt = float(m.split("dt = ")[1].split(" ")[0])
    c = cls(r)
    mk, col, lab = STYLE[c]
    ax.scatter(2 * dt * eta / 0.5, y + 0.1 * (hash(r["label"]) % 5 - 2) / 2, marker=mk, c=col, s=60,
               label=lab if c not in seen else None)
    seen.add(c)
ax.axvline(1.0, c="black", ls="-")
ax.text(1.02, 1.3, "current refusal\ndt = m/(2 eta)", fontsize=8)
ax.axvline(0.3, c="grey", ls="--")
ax.text(0.31, 1.3, "proposed 0.3", fontsize=8, color="grey")
ax.set_yticks([0, 1])
ax.set_yticklabels(["eta_n from e_n\n(0.1 .. 0.5)", "eta_t given"])
ax.set_ylim(-0.6, 1.6)
ax.set_xscale("log")
ax.set_xlabel("dt / (m_ss / (2 eta))   (m_ss = 0.5)")
ax.set_title("dashpots: dt against m_eff / eta")
ax.legend(fontsize=7, loc="lower left")
fig.tight_layout()
checks.savefig_whole(fig, OUT, dpi=90)
print(OUT)

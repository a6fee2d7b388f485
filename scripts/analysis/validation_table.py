#!/usr/bin/python3
"""Render docs/validation/results.json as the side-by-side table of
docs/VALIDATION.md: for every quantity the paper's value, ours with its
uncertainty, the difference, and whether they agree within the uncertainty
(|ours - paper| <= 2 u).  The table replaces the text between the markers
<!-- results:NAME:begin --> and <!-- results:NAME:end --> of the target file.

    scripts/analysis/validation_table.py docs/validation/results.json \
        --doc docs/VALIDATION.md --name reduced

Given scripts/sensitivity.py's sensitivity.json (a list of rows) it renders
the sensitivity table instead: F_Y by each protocol at both phi and theta0
per choice ("< x": moving at every grid force, the smallest being x).
"""
import argparse
import json
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis import checks  # noqa: E402

ROWS = [
    ("yield_force/0.75", "yield force F_Y at phi = 0.75 [kn d]"),
    ("yield_force/0.80", "yield force F_Y at phi = 0.80 [kn d]"),
    ("yield_force_rest/0.75", "F_Y from rest (fraction moving crosses 1/2) at phi = 0.75"),
    ("yield_force_rest/0.80", "F_Y from rest at phi = 0.80"),
    ("yield_force_stopping/0.75", "F_Y stopping (moving start, force stepped down) at phi = 0.75"),
    ("yield_force_stopping/0.80", "F_Y stopping at phi = 0.80"),
    ("yield_force_ramp/0.75", "F_Y ramp (force at the first 1 d moved) at phi = 0.75"),
    ("yield_force_ramp/0.80", "F_Y ramp at phi = 0.80"),
    ("theta0", "theta0 of the Gaussian sigma_rr (Eq. 5)"),
    ("C_over_eq7", "C / C(Eq. 7), below yield"),
    ("sigma_xy_sim_over_airy", "sigma_xy sim / Airy (Eq. 11), D/2+2d < r < D/2+8d"),
    ("sigma_xx_sim_over_airy", "sigma_xx sim / Airy (Eq. 11), same annulus"),
    ("theta0_load", "theta0, load-induced (sigma_rr(F) - sigma_rr(F = 0))"),
    ("C_over_eq7_load", "C / C(Eq. 7), load-induced"),
    ("sigma_xy_sim_over_airy_load", "sigma_xy sim / Airy, load-induced (field(F) - field(0))"),
    ("sigma_xx_sim_over_airy_load", "sigma_xx sim / Airy, load-induced"),
    ("dyn_coeff_over_eq3/0.75", "V^2 coefficient / Eq. 3 at phi = 0.75"),
    ("dyn_coeff_over_eq3/0.80", "V^2 coefficient / Eq. 3 at phi = 0.80"),
    ("drop_peak_large", "larger peak of ((D/d)^2+1) dV/V"),
]


def fmt(x):
    if isinstance(x, int) and not isinstance(x, bool):
        x = float(x) if abs(x) < 1e308 else math.inf  # an integer beyond a double (1 and 400 zeros)
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return "%.3g" % x


class Malformed(ValueError):
    """A results file whose structure is not what report.py or sensitivity.py writes."""


def _number(x, where):
    """x where it is a number or null, else Malformed naming where."""
    if x is None or (isinstance(x, (int, float)) and not isinstance(x, bool)):
        return x
    raise Malformed("%s is %s, expected a number or null" % (where, json.dumps(x)))


def lookup(res, key):
    node = res
    for part in key.split("/"):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def table(res):
    """The side-by-side table.  report.py writes every quantity it knows (null
    with a note where the runs cannot give it), so a quantity whose whole
    entry is absent comes from a results.json older than it: its row is left
    out and its key named after the table, so that an older set's table still reads
    as it was written.  A part missing from an entry that is there (one phi
    of a yield force) is "not computed".  A value that is no number:
    Malformed."""
    out = ["| quantity | paper | ours | ours - paper | agrees (2 sigma) |", "|---|---|---|---|---|"]
    older = []
    for key, label in ROWS:
        top = key.split("/")[0]
        if top not in res:
            if top not in older:
                older.append(top)
            continue
        e = lookup(res, key)
        if not isinstance(e, dict):
            out.append("| %s | - | not computed | - | - |" % label)
            continue
        v, u, p = (_number(e.get(k), "%s.%s" % (key.replace("/", "."), k)) for k in ("value", "uncertainty", "paper"))
        if v is None:
            note = e.get("note", "not available")
            out.append("| %s | %s | n/a (%s) | - | - |" % (label, fmt(p), note))
            continue
        ours = "%s +- %s" % (fmt(v), fmt(u)) if u is not None else fmt(v)
        if p is None:
            out.append("| %s | (not given) | %s | - | - |" % (label, ours))
            continue
        diff = v - p
        agree = "yes" if (u is not None and abs(diff) <= 2 * u) else "no"
        out.append("| %s | %s | %s | %s | %s |" % (label, fmt(p), ours, fmt(diff), agree))
    if older:
        out += ["", "Not in these results (their report.py predates them): %s." % ", ".join("`%s`" % k for k in older)]
    return "\n".join(out)


def _pm(row, key):
    v, u = row.get(key), row.get(key + "_err")
    if v is None:
        b = row.get(key.replace("F_Y", "bracket"))
        if isinstance(b, list) and b and b[0] is None and b[1] is not None:
            return "< %s" % fmt(b[1])  # moving at every grid force
        if isinstance(b, list) and len(b) > 1 and b[1] is None and b[0] is not None:
            return "> %s" % fmt(b[0])  # stuck at every grid force
        return "-"
    return "%s +- %s" % (fmt(v), fmt(u)) if u is not None else fmt(v)


def _check_row(r, i):
    if not isinstance(r, dict):
        raise Malformed("row %d is %s, expected an object (sensitivity.py's row)" % (i, json.dumps(r)))
    for tag in ("", "_stopping", "_ramp", "_fit"):
        for k in ("075", "080"):
            for key in ("F_Y%s_%s" % (tag, k), "F_Y%s_%s_err" % (tag, k)):
                _number(r.get(key), "row %d: %s" % (i, key))
            b = r.get("bracket%s_%s" % (tag, k))
            if b is not None and not (isinstance(b, list) and len(b) == 2):
                raise Malformed("row %d: bracket%s_%s is %s, expected a list [low, high]" % (i, tag, k, json.dumps(b)))
            for x in b or []:
                _number(x, "row %d: bracket%s_%s's bound" % (i, tag, k))
    for key in ("theta0", "theta0_err"):
        _number(r.get(key), "row %d: %s" % (i, key))


def sensitivity_table(rows):
    """scripts/sensitivity.py's rows as the sensitivity table of VALIDATION.md
    (a row or value of another type: Malformed)."""
    for i, r in enumerate(rows):
        _check_row(r, i)
    out = ["| choice | value | F_Y rest 0.75 / 0.80 | F_Y stopping 0.75 / 0.80 | F_Y ramp 0.75 / 0.80 "
           "| V^2 intercept 0.75 / 0.80 | theta0 |", "|---|---|---|---|---|---|---|"]
    out.append("| paper | | 0.011 / 0.018 | | | 0.011 / 0.018 | 1.1 |")
    for r in rows:
        cells = [r.get("choice", ""), r.get("value", "")]
        for tag in ("", "_stopping", "_ramp", "_fit"):
            cells.append("%s / %s" % (_pm(r, "F_Y%s_075" % tag), _pm(r, "F_Y%s_080" % tag)))
        t = r.get("theta0")
        if t is None:
            cells.append("-")
        elif t > 3.0:  # the fit ran into its bound pi: no Gaussian in the profile
            cells.append("fit failed (theta0 at the bound pi)")
        else:
            cells.append("%s +- %s" % (fmt(t), fmt(r.get("theta0_err"))))
        out.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results")
    ap.add_argument("--doc", help="markdown file to update in place (else print)")
    ap.add_argument("--name", default="main", help="marker name")
    a = ap.parse_args()
    checks.file_in(ap, a.results, "results")
    if a.doc:
        checks.file_in(ap, a.doc, "--doc")
        checks.file_out(ap, a.doc, "--doc")
    try:
        with open(a.results) as f:
            res = json.load(f)
    except (ValueError, RecursionError) as e:  # RecursionError: nested too deep
        ap.error("results '%s' is not JSON: %s" % (a.results, e))
    if not isinstance(res, (dict, list)):
        ap.error("results '%s' is not report.py's results.json nor sensitivity.py's list" % a.results)
    try:
        t = sensitivity_table(res) if isinstance(res, list) else table(res)
    except Malformed as e:
        ap.error("results '%s' is not report.py's results.json nor sensitivity.py's list: %s" % (a.results, e))
    if not a.doc:
        print(t)
        return 0
    try:
        with open(a.doc, encoding="utf-8") as f:
            doc = f.read()
    except UnicodeDecodeError as e:
        ap.error("--doc '%s' is not UTF-8 text (%s)" % (a.doc, e))
    begin, end = "<!-- results:%s:begin -->" % a.name, "<!-- results:%s:end -->" % a.name
    pat = re.compile(re.escape(begin) + ".*?" + re.escape(end), re.S)
    if not pat.search(doc):
        ap.error("--doc '%s' has no %s ... %s markers" % (a.doc, begin, end))
    doc = pat.sub(lambda m: begin + "\n" + t + "\n" + end, doc)
    checks.write_whole(a.doc, doc, "validation_table")  # a full disk never leaves the document cut
    return 0


if __name__ == "__main__":
    sys.exit(checks.interruptible(main, "validation_table", "nothing written: --doc is rewritten at the end"))

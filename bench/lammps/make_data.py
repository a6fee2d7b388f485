#!/usr/bin/python3
"""Convert a granular_drag packing (granular_drag_sim --write-packing) into a
LAMMPS data file for bench/lammps/in.drag, and derive the contact constants.

    make_data.py PACKING DATA [--e-n 0.8] [--vars VARSFILE]

PACKING: header "# granular_drag packing: Lx .. Ly .. n_grains .. n_walls .. dt ..",
then "index species diameter mass x y" (species 0 small, 1 large, 2 intruder,
3 wall).  Atom i gets LAMMPS id i+1 (the intruder, index 0, is id 1) and type
species+1.

The data file is atom_style sphere ("id type diameter density x y z").  This
LAMMPS (29 Sep 2021, Debian 20220106) turns density into mass with the 3D
sphere volume even with `dimension 2` (its `set density/disc` exists for the
2D case), so density = m / (4/3 pi a^3) here; in.drag then sets the masses
explicitly per type with `set type T mass M` anyway and prints them, so the
convention cannot silently change the masses (1, 1.96, 100; walls 1, frozen).

eta_n: our engine takes e_n (small-small, m_eff = 1/2) and inverts the
closed form of the *clamped* linear law (F_n = max(0, kn delta - eta_n v_n)),
src/core/scene.cpp; the same bisection is done here.  The resulting
constants are written to VARSFILE as LAMMPS `variable ... equal` lines.
"""
import argparse
import math
import sys

KN = 1.0


def clamped(kn, eta, m):
    """(e_n, t_contact) of the clamped linear spring-dashpot for m_eff = m."""
    g = eta / (2 * m)
    w2 = kn / m - g * g
    if w2 <= 0:
        return 0.0, math.inf
    w = math.sqrt(w2)
    tf = (math.pi - math.atan2(eta * w, kn - eta * g)) / w
    vel = math.exp(-g * tf) * (math.cos(w * tf) - g / w * math.sin(w * tf))
    return abs(vel), tf


def linear(kn, eta, m):
    """e_n of the unclamped law (what gran/hooke/history does: attraction at the end)."""
    g = eta / (2 * m)
    w2 = kn / m - g * g
    if w2 <= 0:
        return 0.0
    return math.exp(-g * math.pi / math.sqrt(w2))


def eta_from_e(kn, e, m):
    if e >= 1:
        return 0.0
    lo, hi = 0.0, 2 * math.sqrt(kn * m)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if clamped(kn, mid, m)[0] > e:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def read_packing(path):
    with open(path) as f:
        head = f.readline().split()
        if len(head) < 3 or head[1] != "granular_drag":
            sys.exit(f"{path}: not a granular_drag packing file")
        kv = dict(zip(head[3::2], head[4::2]))
        rows = []
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            i, sp, d, m, x, y = line.split()
            rows.append((int(i), int(sp), float(d), float(m), float(x), float(y)))
    return float(kv["Lx"]), float(kv["Ly"]), int(kv["n_grains"]), int(kv["n_walls"]), float(kv["dt"]), rows


def pair_table(eta, masses):
    """Per pair type: m_eff, our e_n (clamped, constant eta), and what
    gran/hooke/history would give with gamma_n = eta/m_eff(ss), unclamped."""
    ms, ml, mi = masses
    m_ss = ms * ms / (ms + ms)
    gamma_n = eta / m_ss
    pairs = [("small-small", ms * ms / (2 * ms)), ("small-large", ms * ml / (ms + ml)),
             ("large-large", ml * ml / (2 * ml)), ("small-intruder", ms * mi / (ms + mi)),
             ("large-intruder", ml * mi / (ml + mi)), ("small-wall", ms), ("large-wall", ml)]
    out = []
    for name, m in pairs:
        out.append((name, m, clamped(KN, eta, m)[0], linear(KN, gamma_n * m, m)))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("packing")
    ap.add_argument("data")
    ap.add_argument("--e-n", type=float, default=0.8, help="small-small restitution of the scene (contact.e_n)")
    ap.add_argument("--vars", help="write LAMMPS variable definitions (dt, eta_n, ...) here")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()

    Lx, Ly, ng, nw, dt, rows = read_packing(a.packing)
    if len(rows) != ng + nw + 1:
        sys.exit(f"{a.packing}: {len(rows)} particles, header says {ng} + {nw} + 1")
    mass_of = {}
    for _, sp, d, m, _, _ in rows:
        mass_of.setdefault(sp, (d, m))
    ymax = max(abs(r[5]) + 0.5 * r[2] for r in rows)
    with open(a.data, "w") as f:
        f.write(f"granular_drag packing {a.packing}: Lx {Lx!r} Ly {Ly!r} n_grains {ng} n_walls {nw} dt {dt!r}\n\n")
        f.write(f"{len(rows)} atoms\n4 atom types\n\n")
        f.write(f"{-0.5 * Lx!r} {0.5 * Lx!r} xlo xhi\n")
        f.write(f"{-(ymax + 1.0)!r} {ymax + 1.0!r} ylo yhi\n")
        f.write("-0.5 0.5 zlo zhi\n\nAtoms # sphere\n\n")
        for i, sp, d, m, x, y in rows:
            if m <= 0:
                m = 1.0  # wall: infinite mass in our engine; frozen in LAMMPS (never integrated)
            a3 = (0.5 * d) ** 3
            rho = m / (4.0 / 3.0 * math.pi * a3)
            # LAMMPS wants xlo <= x < xhi
            if x >= 0.5 * Lx:
                x -= Lx
            f.write(f"{i + 1} {sp + 1} {d!r} {rho!r} {x!r} {y!r} 0.0\n")

    masses = (mass_of[0][1], mass_of[1][1], mass_of[2][1])
    eta = eta_from_e(KN, a.e_n, masses[0] * masses[0] / (2 * masses[0]))
    m_ss = 0.5 * masses[0]
    if a.vars:
        with open(a.vars, "w") as f:
            f.write(f"# from {a.packing} (make_data.py)\n")
            f.write(f"variable dt equal {dt!r}\n")
            f.write(f"variable eta_n equal {eta!r}\n")
            f.write(f"variable gamma_n equal {eta / m_ss!r}\n")
            for sp, name in ((0, "small"), (1, "large"), (2, "intruder"), (3, "wall")):
                f.write(f"variable m_{name} equal {mass_of[sp][1] if mass_of[sp][1] > 0 else 1.0!r}\n")
            f.write(f"variable n_grains equal {ng}\n")
    if not a.quiet:
        print(f"{len(rows)} particles ({ng} grains, 1 intruder, {nw} walls), box {Lx:.4f} x {Ly:.4f}, dt {dt:.6g}")
        print(f"eta_n = {eta:.9g} (clamped law, e_n = {a.e_n} small-small); gran/hooke/history gamma_n = {eta / m_ss:.9g}")
        print(f"{'pair':16s} {'m_eff':>8s} {'e_n ours':>9s} {'e_n hooke/history':>18s}")
        for name, m, e_ours, e_hh in pair_table(eta, masses):
            print(f"{name:16s} {m:8.4f} {e_ours:9.4f} {e_hh:18.4f}")


if __name__ == "__main__":
    main()

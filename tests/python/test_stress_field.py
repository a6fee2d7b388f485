import math
import unittest

import numpy as np

import _paths  # noqa: F401
from analysis import stress_field as sf
from analysis import surface_stress as ss
from analysis.bagio import StressGridFrame

F, D, T0 = 0.016, 10.0, 1.1


def fd_second(f, x, y, h=1e-3):
    fxx = (f(x + h, y) - 2 * f(x, y) + f(x - h, y)) / h ** 2
    fyy = (f(x, y + h) - 2 * f(x, y) + f(x, y - h)) / h ** 2
    fxy = (f(x + h, y + h) - f(x + h, y - h) - f(x - h, y + h) + f(x - h, y - h)) / (4 * h * h)
    return fxx, fyy, fxy


class TestAiry(unittest.TestCase):
    def test_eq11_is_second_derivative_of_eq10(self):
        chi = lambda x, y: sf.airy_chi(x, y, F, D, T0)
        rng = np.random.default_rng(0)
        for _ in range(50):
            r = rng.uniform(D / 2, D / 2 + 15)
            th = rng.uniform(-2.8, 2.8)   # away from the cut of theta on the negative x axis
            x, y = r * math.cos(th), r * math.sin(th)
            fxx, fyy, fxy = fd_second(chi, x, y)
            sxx, sxy, syy = sf.airy_stress(x, y, F, D, T0)
            scale = F / r
            self.assertAlmostEqual(sxx / scale, fyy / scale, delta=1e-4)
            self.assertAlmostEqual(sxy / scale, -fxy / scale, delta=1e-4)
            self.assertAlmostEqual(syy / scale, fxx / scale, delta=1e-4)

    def test_eq11_stress_is_divergence_free(self):
        # any Airy field satisfies d sxx/dx + d sxy/dy = 0 and d sxy/dx + d syy/dy = 0
        h = 1e-4
        for (x, y) in [(7.0, 2.0), (-6.0, 4.0), (1.0, -9.0)]:
            s = lambda x, y: sf.airy_stress(x, y, F, D, T0)
            dsxx_dx = (s(x + h, y)[0] - s(x - h, y)[0]) / (2 * h)
            dsxy_dy = (s(x, y + h)[1] - s(x, y - h)[1]) / (2 * h)
            dsxy_dx = (s(x + h, y)[1] - s(x - h, y)[1]) / (2 * h)
            dsyy_dy = (s(x, y + h)[2] - s(x, y - h)[2]) / (2 * h)
            self.assertLess(abs(dsxx_dx + dsxy_dy), 1e-8)
            self.assertLess(abs(dsxy_dx + dsyy_dy), 1e-8)

    def test_airy_sigma_rr_on_surface_is_eq9(self):
        th = np.linspace(-3, 3, 25)
        np.testing.assert_allclose(sf.airy_sigma_rr(th, D / 2, F, D, T0), ss.eq9_profile(th, F, D, T0),
                                   rtol=1e-10, atol=1e-14)

    def test_compression_in_front(self):
        sxx, _, _ = sf.airy_stress(D / 2 + 1, 0.0, F, D, T0)
        self.assertGreater(sxx, 0)


def make_frame(t, X0, Y0, h, nx, ny, field_fn, intruder_xy, lab=True, samples=10):
    xs = X0 + (np.arange(nx) + 0.5) * h
    ys = Y0 + (np.arange(ny) + 0.5) * h
    X, Y = np.meshgrid(xs, ys)
    Lx = nx * h
    xi, yi = intruder_xy
    rel_x = (X - xi + Lx / 2) % Lx - Lx / 2 if lab else X   # periodic in x
    rel_y = Y - yi if lab else Y
    xx, xy, yy = field_fn(rel_x, rel_y)
    z = np.zeros_like(X)
    return StressGridFrame(t=t, origin_x=X0, origin_y=Y0, cell_size=h, nx=nx, ny=ny, kernel_width=2.0,
                           averaging_window=0.0, samples=samples, intruder_frame=not lab, frame_id="bed",
                           contact={"xx": xx, "xy": xy, "yx": xy, "yy": yy},
                           kinetic={"xx": z, "xy": z, "yx": z, "yy": z})


class TestGridAveraging(unittest.TestCase):
    def smooth_field(self, x, y):
        return np.exp(-(x - 3) ** 2 / 50 - y ** 2 / 30), 0.1 * x * np.exp(-(x ** 2 + y ** 2) / 40), np.cos(y / 5)

    def test_lab_frame_moving_intruder_is_recentred(self):
        h, nx, ny = 1.0, 60, 40
        X0, Y0 = -30.0, -20.0
        # intruder moves by whole cells, crossing the periodic boundary (unwrapped x)
        positions = [(0.0, 0.0), (12.0, 1.0), (25.0, -1.0), (41.0, 0.0)]
        frames = [make_frame(10.0 * k, X0, Y0, h, nx, ny, self.smooth_field, p) for k, p in enumerate(positions)]
        pt = np.array([10.0 * k for k in range(4)])
        avg = sf.average_grids(frames, pose_t=pt, pose_x=np.array([p[0] for p in positions]),
                               pose_y=np.array([p[1] for p in positions]))
        xx, xy, yy = self.smooth_field(avg.X, avg.Y)
        inner = (np.abs(avg.Y) < 15) & np.isfinite(avg.xx)
        self.assertGreater(np.count_nonzero(inner), 1000)
        np.testing.assert_allclose(avg.xx[inner], xx[inner], atol=1e-12)
        np.testing.assert_allclose(avg.xy[inner], xy[inner], atol=1e-12)
        self.assertEqual(avg.frames, 4)

    def test_intruder_frame_weighted_average(self):
        f1 = make_frame(1.0, -5, -5, 1.0, 10, 10, lambda x, y: (np.ones_like(x), 0 * x, 0 * x), (0, 0),
                        lab=False, samples=1)
        f2 = make_frame(2.0, -5, -5, 1.0, 10, 10, lambda x, y: (3 * np.ones_like(x), 0 * x, 0 * x), (0, 0),
                        lab=False, samples=3)
        avg = sf.average_grids([f1, f2])
        np.testing.assert_allclose(avg.xx, 2.5)

    def test_annulus_ratio_recovers_scale(self):
        h = 0.5
        xs = np.arange(-30, 30, h) + h / 2
        X, Y = np.meshgrid(xs, xs)
        sxx, sxy, syy = sf.airy_stress(X, Y, F, D, T0)
        rng = np.random.default_rng(1)
        avgs = []
        for _ in range(6):
            n = lambda: rng.normal(0, 2e-5, X.shape)
            avgs.append(sf.FieldAverage(X=X, Y=Y, xx=2.0 * sxx + n(), xy=1.0 * sxy + n(), yy=syy, samples=1, frames=1))
        k, err = sf.bootstrap_ratios(avgs, F, D, T0, n_boot=100, rng=0)
        self.assertAlmostEqual(k["xx"], 2.0, delta=0.02)
        self.assertAlmostEqual(k["xy"], 1.0, delta=0.02)
        self.assertGreater(err["xx"], 0)
        self.assertLess(err["xx"], 0.05)

    def test_ratio_is_blind_to_uniform_pressure(self):
        # Eq. 11's sigma_xx and sigma_xy average to zero over a full annulus, so a
        # confining pressure p0 (absent from Eq. 11) does not bias the scale k;
        # a field that is not Airy-shaped (here a gradient along x) does.
        h = 0.5
        xs = np.arange(-30, 30, h) + h / 2
        X, Y = np.meshgrid(xs, xs)
        sxx, sxy, syy = sf.airy_stress(X, Y, F, D, T0)
        fa = sf.FieldAverage(X=X, Y=Y, xx=1.5 * sxx + 5e-4, xy=sxy + 5e-4, yy=syy + 5e-4, samples=1, frames=1)
        k = sf.annulus_ratios(fa, F, D, T0)
        self.assertAlmostEqual(k["xx"], 1.5, delta=0.01)
        self.assertAlmostEqual(k["xy"], 1.0, delta=0.01)
        fb = sf.FieldAverage(X=X, Y=Y, xx=sxx + 1e-4 * X, xy=sxy, yy=syy, samples=1, frames=1)
        self.assertGreater(sf.annulus_ratios(fb, F, D, T0)["xx"], 1.1)

    def test_ray_profiles(self):
        h = 0.5
        xs = np.arange(-30, 30, h) + h / 2
        X, Y = np.meshgrid(xs, xs)
        sxx, sxy, syy = sf.airy_stress(X, Y, F, D, T0)
        fa = sf.FieldAverage(X=X, Y=Y, xx=sxx, xy=sxy, yy=syy, samples=1, frames=1)
        rays = sf.ray_profiles(fa, F, D, T0, angles=(0.0, math.pi / 4))
        r0 = rays[0.0]
        np.testing.assert_allclose(r0["sim_xx"], r0["airy_xx"], rtol=0.02)


if __name__ == "__main__":
    unittest.main()


class TestEnsembleOffsets(unittest.TestCase):
    def test_sub_cell_offsets_are_interpolated(self):
        # two runs whose grids are the same lattice shifted by 0.3 and -0.4
        # cells; a linear field must come back exact on the first run's grid
        h = 1.0
        xs, ys = np.arange(20) * h, np.arange(10) * h
        X, Y = np.meshgrid(xs, ys)
        lin = lambda x, y: 2.0 * x - 0.5 * y + 1.0  # noqa: E731
        avgs = []
        for off in ((0.0, 0.0), (0.3, -0.4)):
            Xa, Ya = X + off[0], Y + off[1]
            avgs.append(sf.FieldAverage(X=Xa, Y=Ya, xx=lin(Xa, Ya), xy=lin(Xa, Ya), yy=lin(Xa, Ya), samples=1, frames=1))
        m = sf.ensemble_average(avgs)
        inner = np.isfinite(m.xx)
        inner[:, :2] = inner[:, -2:] = False
        inner[:2, :] = inner[-2:, :] = False
        np.testing.assert_allclose(m.xx[inner], lin(X, Y)[inner], atol=1e-9)
        bad = sf.FieldAverage(X=X[:, :5], Y=Y[:, :5], xx=X[:, :5], xy=X[:, :5], yy=X[:, :5], samples=1, frames=1)
        with self.assertRaises(ValueError):
            sf.ensemble_average([avgs[0], bad])

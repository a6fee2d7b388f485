// Two-grain collisions simulated with the engine's own contact law and
// integrator: the measured normal and tangential restitution and the contact
// duration of one pair type.  Used by the tests (against the closed forms)
// and by the analysis (e_t for Eq. 3, which has no closed form for a
// Coulomb-capped tangential spring-dashpot with kt = kn, eta_t = eta_n).
#pragma once

#include <functional>

#include "granular_drag/core/scene.h"

namespace granular_drag {

struct BinaryCollision {
  double e_n;             // -v_n(after)/v_n(before) of the relative normal velocity
  double e_t;             // -v_t(after)/v_t(before) of the contact-point slip velocity
  double t_contact;       // duration of the contact [t0]
  double max_overlap;     // [d]
  double momentum_error;  // |P_after - P_before| / |P_before|
};

// A grain of diameter d1 meets a body of diameter d2 (masses by areal
// density; d2 may be the intruder's size) with relative speed `speed` at
// impact angle `angle` between the relative velocity and the line of centres
// at contact (0: head-on), with bottom friction and gravity off.
// `base` supplies the contact parameters and dt_fraction.  `cancelled`, if
// given, is asked every 1024 steps; when it says true the collision stops
// and every field is NaN.
BinaryCollision simulateBinaryCollision(const Scene& base, double d1, double d2, double speed, double angle,
                                        const std::function<bool()>& cancelled = {});

// e_t averaged over impact parameters uniform in [0, R) (K collisions): the
// value Eq. 3's collision model needs, for grain d1 on body d2.  NaN if
// `cancelled` stopped it.
double meanTangentialRestitution(const Scene& base, double d1, double d2, int K = 16,
                                 const std::function<bool()>& cancelled = {});

// About the steps meanTangentialRestitution takes (each collision: the
// approach gap at its speed, then about two contact times): for the tool's
// work estimate.
double meanTangentialRestitutionSteps(const Scene& base, double d1, double d2, int K = 16);

}  // namespace granular_drag

// Scene: every parameter of a run, its units, its valid range, and the
// quantities derived from it (masses, damping, restitution per pair type,
// collision times, time step, box size).  The keys' types, units and ranges
// are declared once, as data, in sceneParams() (scene.cpp; param.h); the
// defaults are the initializers below.  validate() checks against that
// table; the YAML loader, the headless tool and the ROS node all call it and
// report its message verbatim, and --list-keys and README's table are
// generated from the same table.
//
// Units are the paper's reduced units (docs/physics.md, "Units"): small-grain
// diameter d = 1, small-grain mass m = 1, normal stiffness kn sets the force
// scale (kn = 1 in the paper's scenes).  Time unit t0 = sqrt(m/kn).
#pragma once

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "granular_drag/core/drive_schedule.h"
#include "granular_drag/core/param.h"

namespace granular_drag {

// Raised by validate() and by the scene loader: names the key, the value and
// the valid range, e.g. "phi = 0.95 is out of range: valid (0.05, 0.86]".
struct SceneError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Enum keys are enum classes over int, their values the indices of the
// key's choices in sceneParams() (param.h, setEnumValue).
enum class DriveMode : int { Force, Velocity, Held };
enum class BottomLaw : int { Static, Regularised, Kinetic };
enum class ScheduleShape : int { Steps, Linear };
enum class PhiArea : int { Free, Box, Inner };
const char* toString(DriveMode m);
DriveMode driveModeFromString(const std::string& s);  // throws SceneError

// What preparePacking reports to Scene::packing.progress.
struct PackingProgress {
  // "placement" (sizing the arrays, random placement, renumbering),
  // "relaxation" (the stages below), "setup" (the engine's first list and forces)
  const char* phase = "relaxation";
  int stage = 0, stages = 0;        // growth stage (0..stages; the last relaxes to packing.max_overlap)
  long iteration = 0, budget = 0;   // FIRE iterations in this stage and its budget
  double max_overlap = 0, tol = 0;  // largest overlap now, and the stage's target [d]
};

struct Scene {
  // ---- top level (the paper's symbols) ----
  double phi = 0.80;          // area fraction of grains + intruder in the free area (see box)
  double drag_force = 0.025;  // F_drag along +x on the intruder [kn d]
  uint64_t seed = 1;          // packing seed
  double dt_fraction = 0.04;  // dt = dt_fraction * t_c(stiffest, lightest pair); t_c/25 chosen from the
                              // run-time/error sweep (docs/PERFORMANCE.md)

  struct Grains {
    int n = 2000;                 // number of mobile grains N
    double size_ratio = 1.4;      // large/small diameter r
    double small_fraction = 0.5;  // number fraction of small grains
  } grains;

  struct Intruder {
    double diameter = 10.0;  // D [d]
    double mass = -1.0;      // M [m]; < 0 means (D/d)^2 m (same areal density)
  } intruder;

  // Normal: F_n = kn delta - eta_n v_n (constant-coefficient dashpot, clamped
  // at zero: no attraction).  Either e_n (restitution of a small-small pair,
  // eta_n derived) or eta_n itself is given; the other is < 0.
  struct Contact {
    double kn = 1.0;
    double kt = 1.0;      // tangential spring (paper: kt = kn)
    double e_n = 0.8;     // restitution of the small-small pair (the model's, no attraction)
    double eta_n = -1.0;  // normal dashpot coefficient [sqrt(m kn)]; < 0: derived from e_n
    double eta_t = -1.0;  // tangential dashpot; < 0: eta_t = eta_n (paper)
    double mu = 0.3;      // grain-grain (and grain-intruder, grain-wall) Coulomb coefficient
  } contact;

  struct Bottom {
    double mu_b = 0.3;  // grain-bottom Coulomb coefficient
    // true: the friction force is mu_b m_i g (docs/physics.md, "Equation of motion": the units need
    // the m_i the printed Eq. 1 omits); false: mu_b g for every grain
    // whatever its mass (Eq. 1 as printed, with g a force per grain).
    bool mass_weighted = true;
    double g = 1.0e-4;  // gravitational acceleration [kn d / m]
    // How the plate holds a grain at rest (bottom.h; the paper's Eq. 1 only
    // says u_i, the unit vector of v_i): Static, exact Coulomb static
    // friction; Regularised, the force mu_b m g v/max(|v|, v_reg), so a
    // grain under a sub-threshold force creeps; Kinetic, -mu_b m g v/|v| with
    // the unit vector of a zero velocity taken as zero, as a plain force loop
    // does: nothing holds a resting grain but its neighbours.
    BottomLaw law = BottomLaw::Static;
    double v_reg = 1.0e-3;  // [d/t0] Regularised only
  } bottom;

  struct Box {
    double aspect = 1.0;  // Lx / Ly
    // Which area phi divides by (the paper: "packing fraction", no more):
    // Free, Lx Ly less the wall disks' halves inside the box (Ly between wall
    // centres); Box, Lx Ly; Inner, Lx (Ly - d_w), Ly measured between the
    // walls' inner tangents.  Same phi, different boxes: at N = 2000 and
    // phi = 0.80 the three give an actual free-area fraction of 0.800, 0.812
    // and 0.797.
    PhiArea phi_area = PhiArea::Free;
  } box;

  // Bumpy walls: fixed particles centred on y = +-Ly/2.
  struct Walls {
    double diameter = 1.0;  // [d]
    double spacing = 1.0;   // centre-to-centre [d]; adjusted so that Lx is a whole number of spacings
  } walls;

  struct Neighbor {
    double skin = 0.3;  // Verlet skin [d]
  } neighbor;

  // Speed options (docs/PERFORMANCE.md).  threads never changes a result
  // (bitwise); sleep is an approximation whose cost in accuracy is measured.
  struct Compute {
    int threads = 1;  // OpenMP threads for the step (1: the serial loops)
  } compute;

  // Sleeping grains (src/core/sleep.cpp): a grain whose speed (and a|w|)
  // stayed below `velocity` and whose contact force and torque/a stayed
  // below its static bottom friction mu_b m g for `time` is frozen and
  // skipped until its force exceeds mu_b m g again.
  struct Sleep {
    bool enabled = false;
    double velocity = 1.0e-4;  // [d/t0]
    double time = 10.0;        // [t0]
    bool start_asleep = true;  // the packed bed counts as calm for `time` already
  } sleep;

  struct Drive {
    DriveMode mode = DriveMode::Force;
    double velocity = 0.0;  // prescribed v_x in Velocity mode [d/t0]
    // A drag force that changes during the run (drive_schedule.h): "t:F, ...";
    // empty: the constant drag_force.
    std::string schedule;
    ScheduleShape schedule_shape = ScheduleShape::Steps;
  } drive;

  // The engine's self-check (engine.h, HealthError).
  struct Health {
    double max_overlap =
        0.1;  // largest overlap tolerated [d]: what a contact may physically reach (docs/STABILITY.md)
    double max_energy_residual = 1.0;  // |ledger residual| / (work + initial energy) tolerated (ledger on)
    int check_interval = 1000;         // steps between energy checks
  } health;

  struct Packing {
    double max_overlap = 1.0e-4;  // target largest overlap after preparation [d]
    int max_iterations = 200000;  // relaxation iteration budget
    // Not a key (never read from or written to a file, no effect on the
    // result): called by preparePacking about every 2e5 particle visits of
    // any of its loops (placement, renumbering, relaxation, the rows of a
    // neighbour build) and by Engine(Scene) while it builds its first list;
    // returning false cancels the packing (PackingCancelled, core/packing.h).
    // The headless tool shows progress and honours SIGINT/SIGTERM with it.
    std::function<bool(const PackingProgress&)> progress;
  } packing;

  // ---- derived (filled by derive(); read-only for callers) ----
  struct Derived {
    double d_small = 1.0, d_large = 1.4;
    double m_small = 1.0, m_large = 1.96;
    double intruder_mass = 100.0;
    double eta_n = 0, eta_t = 0;
    double Lx = 0, Ly = 0;
    int n_wall_per_side = 0;
    double wall_spacing = 1.0;
    double free_area = 0;  // Lx*Ly minus the wall disks' halves inside the box (achievedPhi's area)
    double t_c_min = 0;    // smallest collision time over all pair types
    double dt = 0;
    int n_small = 0, n_large = 0;
  } derived;

  // Restitution and collision time of one pair type, for the report.
  struct PairType {
    std::string name;
    double m_eff;      // effective mass (m_i for a fixed wall)
    double t_c;        // half period pi/omega of the damped spring (sets dt; inf if overdamped)
    double e_n;        // normal restitution of the model (no attraction)
    double t_contact;  // overlap duration of the model (no attraction)
  };

  // Throws SceneError naming the key, its value and the valid range: every
  // key of sceneParams() against its declared range.
  void validate() const;
  // drive.schedule parsed (drive_schedule.h); throws SceneError.
  DriveSchedule driveSchedule() const;
  // Fills `derived`; calls validate() first.
  void derive();
  std::vector<PairType> pairTypes() const;  // after derive()
};

// The scene's keys, declared once: the key's spec (type, units, range,
// help) and where its value lives in a Scene.  In file order; the io layer
// adds the run's keys (io/scene_file.h) and binds both to YAML.
struct SceneParam {
  ParamSpec spec;
  void* (*field)(Scene&);
};
const std::vector<SceneParam>& sceneParams();
// nullptr when `key` is not a scene key
const SceneParam* findSceneParam(const std::string& key);

// Linear spring-dashpot closed forms (docs/physics.md, "Linear spring-dashpot facts").
// (scene.cpp explains both laws.)
double collisionTime(double kn, double eta, double m_eff);      // pi/omega; inf if overdamped
double restitutionLinear(double kn, double eta, double m_eff);  // exp(-gamma t_c), with attraction
double restitution(double kn, double eta, double m_eff);        // no attraction (the model); 0 if overdamped
double contactDuration(double kn, double eta, double m_eff);    // no attraction
double etaFromRestitution(double kn, double e, double m_eff);   // inverse of restitution()

}  // namespace granular_drag

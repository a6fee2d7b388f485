// Engine: owns the scene, the state, the neighbour list and the ledgers, and
// advances them.  The public surface a shell (headless tool, ROS node,
// benchmarks, tests) needs, and nothing ROS.
//
// One step (Engine::step, src/core/engine.cpp) is a fixed list of named
// phases, Box2D v3 style, each in a file of its own concern and timed into
// `profile()`:
//   kickDrift      integrate.cpp  half kick (with bottom friction), drift,
//                                 wrap, predict v, drive work
//   nl_.update     neighbors.cpp  Verlet-list rebuild when some particle
//                                 moved > skin/2
//   computeForces  forces.cpp     the contact law (contact.h) over the list
//                                 (pairs.h), the overlap guard, drag, load cell
//   wakePass       sleep.cpp      (sleep.enabled) wake pushed sleepers
//   secondKick     integrate.cpp  second half kick, drive constraint
//   sleepPass      sleep.cpp      (sleep.enabled) put calm grains to sleep
//   checkEnergy    health.cpp     every health.check_interval steps (ledger on)
// Observables are computed outside the step (diagnostics.cpp,
// observables.cpp), from what the step recorded when asked (contact
// records), so that nothing is done when nobody asks.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "granular_drag/core/contact.h"
#include "granular_drag/core/neighbors.h"
#include "granular_drag/core/scene.h"
#include "granular_drag/core/state.h"

namespace granular_drag {

// The engine watches its own health every step at negligible cost: any
// non-finite velocity (a NaN or inf anywhere), an overlap above
// scene.health.max_overlap, or (ledger on) an energy residual above
// scene.health.max_energy_residual of the work stops the step with this
// error, which says what happened, when, and which particles.  Further
// step() calls throw the same error until
// reset(), so nothing non-finite is ever handed on (the state is left where
// the failing step stopped, for inspection).
struct HealthError : std::runtime_error {
  HealthError(const std::string& what, uint64_t step, double time, std::vector<int> particles)
      : std::runtime_error(what), step(step), time(time), particles(std::move(particles)) {}
  uint64_t step;
  double time;
  std::vector<int> particles;
};

// One contact as the stress observables need it.
struct ContactRecord {
  int32_t i, j;
  double fx, fy;  // force on i from j [kn d]
  double rx, ry;  // r_i - r_j, minimum image [d]
  double cx, cy;  // contact point (on i's surface, wrapped) [d]
  // Default construction leaves the fields unset (no zero fill): the
  // vectorised kernel sizes the record vector to the whole list at each
  // recording step and writes every slot it keeps (forces_vector.cpp); a
  // zero fill of the ~60 % of slots it then cuts off cost 9 M Ir per 300
  // recording steps (callgrind).
  ContactRecord() {}
  ContactRecord(int32_t i_, int32_t j_, double fx_, double fy_, double rx_, double ry_, double cx_,
                double cy_)
      : i(i_), j(j_), fx(fx_), fy(fy_), rx(rx_), ry(ry_), cx(cx_), cy(cy_) {}
};

// Energy ledger, all in kn d^2.  Balance:
//   kinetic + elastic - initial = work_in - dissipated_*  (+ residual)
struct EnergyLedger {
  double kinetic = 0, elastic = 0, initial = 0;
  double work_in = 0;                // by F_drag (force mode) or by the speed controller
  double dissipated_normal = 0;      // normal dashpot (and no-attraction clamp)
  double dissipated_tangential = 0;  // tangential dashpot while sticking
  double dissipated_sliding = 0;     // Coulomb sliding between particles
  double dissipated_bottom = 0;      // bottom-plate friction, -m dv_b.(v0 + v')/2 per half kick (bottom.h)
  double dissipated_sleep = 0;       // kinetic energy a grain had when it fell asleep (sleep.enabled)
  double residual() const;           // signed, kn d^2
  double relativeResidual() const;   // residual / max(work_in, total dissipated, initial)
};

struct StepProfile {
  double kick_drift = 0, neighbors = 0, forces = 0, kick = 0;  // seconds, cumulative
  uint64_t steps = 0;
  int rebuilds = 0;
  double total() const { return kick_drift + neighbors + forces + kick; }
};

struct IntruderState {
  double x, y;    // x unwrapped [d]
  double vx, vy;  // [d/t0]
  double w;       // [1/t0]
  double fx, fy;  // contact force of the grains on the intruder (the load cell) [kn d]
  double torque;  // [kn d^2]
  double angle;   // rotation angle [rad], counter-clockwise, integrated from w (State::intruder_angle)
};

class Engine {
 public:
  // Validates and derives the scene, prepares the packing from scene.seed.
  explicit Engine(Scene scene);

  // Checkpoint and restart (checkpoint.h) restore the full state through this.
  friend struct CheckpointIO;

  // New packing from `seed`; time keeps running (monotonic), ledgers restart.
  // The bed is packed aside and swapped in: when the packing fails
  // (SceneError) or its hook cancels it (PackingCancelled), the engine is
  // left as it was.
  void reset(uint64_t seed);

  // Advance n steps.  If record_last, the last step also records every
  // contact into contacts() (for stress observables).
  void step(int n = 1, bool record_last = false);

  // The one drive command; may change between any two steps.  It owns the
  // mode switch:
  //   Force     value = F_drag on the intruder along +x [kn d]; the intruder is free
  //   Velocity  value = the intruder's imposed speed along +x [d/t0]; no rotation
  //   Held      value ignored; the intruder is held at rest
  // A switch that changes the intruder's velocity is counted as work by the drive.
  // A command ends the scene's drive.schedule for the rest of the run.
  void command(DriveMode mode, double value);
  bool scheduleActive() const { return schedule_on_; }
  DriveMode driveMode() const { return mode_; }
  double dragForce() const { return drag_force_; }
  double driveVelocity() const { return drive_velocity_; }
  // The mode's value in force: the force [kn d], the speed [d/t0], 0 held.
  double driveCommand() const {
    return mode_ == DriveMode::Velocity ? drive_velocity_ : mode_ == DriveMode::Force ? drag_force_ : 0.0;
  }

  // A constant external force on one particle (a grain pushed by a probe, a
  // test); applied in the force phase, counted as work_in by the ledger.
  void setExternalForce(int i, double fx, double fy);

  // The energy ledger costs a few flops per contact; off by default.
  void enableLedger(bool on);
  // The serial force phase's two forms (forces_vector.cpp), the same bits
  // either way: Auto (the default) takes the vectorised one for beds of up
  // to kVectorMaxParticles particles, where it pays (its gathers hit the
  // cache), and the scalar loop of forces.cpp above; the tests that compare
  // them and the bench (--kernel) pick one.
  enum class Kernel { Auto, Vector, Scalar };
  void useKernel(Kernel k) { kernel_ = k; }
  static constexpr int kVectorMaxParticles = 65536;
  bool ledgerEnabled() const { return ledger_on_; }

  const Scene& scene() const { return scene_; }
  // compute.threads between steps (a resumed run on another machine): the
  // results are the same bits for any count (engine.cpp).
  void setThreads(int threads);
  // The hook reset()'s packings poll (Scene::packing.progress), e.g. for an
  // engine restored from a checkpoint, whose scene came without one.
  void setPackingProgress(std::function<bool(const PackingProgress&)> hook) {
    scene_.packing.progress = std::move(hook);
  }
  const State& state() const { return s_; }
  State& mutableState() { return s_; }  // tests: set up collisions by hand
  const NeighborList& neighbors() const { return nl_; }
  double dt() const { return dt_; }
  double time() const { return s_.time; }
  uint64_t stepCount() const { return s_.step; }

  IntruderState intruder() const;
  const std::vector<ContactRecord>& contacts() const { return contacts_; }
  EnergyLedger energy() const;  // kinetic and elastic evaluated now
  const StepProfile& profile() const { return profile_; }
  double maxOverlapSeen() const { return max_overlap_seen_; }  // [d]
  double currentMaxOverlap() const;                            // [d], evaluated now
  double achievedPhi() const;
  uint64_t stateHash() const;  // FNV-1a over positions, velocities, spins, history, time

  // Tests build bespoke states (two grains, one grain on the plate): call
  // after editing mutableState() so the list and forces are consistent.
  void rebuildAfterEdit();

  // Sleeping (scene.sleep): which particles are asleep now (walls always
  // count as asleep); empty unless sleep.enabled.
  const std::vector<uint8_t>& asleep() const { return asleep_; }
  int sleepingCount() const;
  // A sleeping bed on T > 1 threads runs a step's regions on T threads only
  // while at least T * kAwakePerThread grains are awake, else on one
  // (engine.cpp says why; the results do not depend on it).
  static constexpr int kAwakePerThread = 8192;

  // The energy check of the health guard now (it also runs every
  // health.check_interval steps): a caller ending a short run calls it so
  // that no run escapes the check.  Throws HealthError.
  void checkHealthNow();

  // Set when a HealthError stopped the engine; cleared by reset().
  bool failed() const { return failure_ != nullptr; }
  const HealthError* failure() const { return failure_.get(); }

 private:
  struct FromState {};
  Engine(Scene scene, State state, FromState);  // no packing: for CheckpointIO
  void configureFromScene();

  // integrate.cpp: velocity Verlet with predicted velocities and the bottom
  // friction as an impulse cap inside each half kick
  void kickDrift();                // phase 1: remember v(t), half kick, drift, predict v(t+dt), drive work
  void secondKick();               // phase 4: the controller's work, second half kick
  void kickDriftIntruder();        // kickDrift's intruder part (kick, drift, prediction, constraint)
  void driveWork();                // kickDrift's ledger part: the drive's and external forces' work
  void secondKickIntruder();       // secondKick's intruder part (the controller's work, the kick)
  void kickAllGrains(bool drift);  // one half kick of every mobile grain; drift: their drift fused in
  void kickIntruder();             // the intruder's half kick (its force, or the imposed velocity)
  int kickBlocks();  // before the grains' blocks (one thread): blk_ sized, awake list fresh; their count
  int kickGrainRange(bool drift, int b0, int b1);  // grain blocks [b0, b1) (any thread); finiteness flags
  void kickGrainsEnd(int nb, int bad);             // after them (one thread): plate dissipation, check
  template <BottomLaw Law, bool Drift>
  int kickGrains(double h, int b0, int b1);  // kickGrainRange per bottom.law; Drift: and their drift
  template <BottomLaw Law, bool Drift, bool Ledger>
  int kickGrainsAs(double h, int b0, int b1);

  // step_team.cpp: step() on a team of threads (slabs_): one parallel
  // region for many steps, the phases apart by a spinning barrier
  void stepTeam(int n, bool record_last);
  // engine.cpp: one step (the ordinary loop's body), its part from the
  // force phase on (after the list's update), and its end (time, count,
  // energy check)
  void stepOne(bool record);
  void stepFromForces(bool record);
  void scheduleForce();  // drive.schedule's force at the force time t + dt (drive_schedule.h)
  void endStep();
  template <bool Friction, bool Ledger>
  void stepTeamAs(int n, bool record_last);
  void applyDriveConstraint();
  void configureThreads();                  // nt_ and the kernels from scene_.compute.threads
  double bottomFrictionLimit(int i) const;  // largest static bottom friction force on grain i

  // forces.cpp: the force phase
  void computeForces(bool record);  // dispatches Friction x Ledger (x Record) to one kernel
  template <bool Friction, bool Ledger, bool Record>
  void forcesSerial();  // threads = 1, no sleep: the reaction goes straight to fx[j]
  template <bool Friction, bool Ledger>
  void forcesBuffered(bool record);  // threads > 1 or sleep: per-pair buffer + gather
  bool ensurePairBuffers();          // true when the list was rebuilt since the last call
  template <bool Friction, bool Ledger, bool Record>
  void forcesVector();         // forces_vector.cpp: the serial kernel's bits in a law pass + a sum pass
  void ensureVectorBuffers();  // pair owners and per-pair buffers, after each list rebuild
  template <bool Friction, bool Ledger>
  void forcesSlabs();  // threads > 1, no sleep: one slab of rows per thread, cross pairs buffered
  void ensureSlabs();  // the slabs, boundary rows and cross lists of the current list
  int slabsPrepare();  // before a slab force phase (one thread): ensureSlabs, blk_; boundary rows
  template <bool Ledger>
  void slabsFinish(double max_ov);  // after it (one thread): finishForces, the ledger's partials
  template <bool Friction, bool Ledger>
  double slabBoundaryRow(int r);  // phase A: boundary row r into the buffer; its largest overlap
  template <bool Friction, bool Ledger>
  double slabRows(int sl);           // phase B: the rows of slab sl; their largest overlap
  void finishForces(double max_ov);  // overlap guard, load cell, drive, external forces

  // sleep.cpp
  void initSleep();
  void wakePass();
  void sleepPass();
  void setAsleep(int i, bool on);
  const std::vector<int32_t>& awakeGrains();  // awake_, refreshed if stale
  void refreshActive();                       // active_ from asleep_ and awake_nbrs_, if stale
  void activateNewFrozenPairs();              // after a carried rebuild: + the ends of new frozen pairs

  // health.cpp
  [[noreturn]] void fail(const std::string& what, std::vector<int> particles);
  void checkOverlap(double max_ov);
  void checkFinite();
  void checkEnergy();

  // diagnostics.cpp
  double kineticEnergy() const;
  double elasticEnergy() const;

  // Fixed blocks of rows / particles: the unit of parallel work and of the
  // ledger's partial sums, so that neither depends on the thread count.
  static constexpr int kBlock = 256;

  Scene scene_;
  State s_;
  NeighborList nl_;
  ContactParams cp_{};
  double dt_ = 0;
  DriveMode mode_ = DriveMode::Force;
  double drag_force_ = 0;
  DriveSchedule schedule_;  // drive.schedule; sets drag_force_ each step while schedule_on_
  bool schedule_on_ = false;
  double drive_velocity_ = 0;
  bool friction_on_ = true;
  bool ledger_on_ = false;
  double intruder_cfx_ = 0, intruder_cfy_ = 0, intruder_ctq_ = 0;
  double max_overlap_seen_ = 0;
  EnergyLedger ledger_;
  StepProfile profile_;
  std::vector<ContactRecord> contacts_;
  struct External {
    int i;
    double fx, fy;
  };
  std::vector<External> external_;
  std::shared_ptr<HealthError> failure_;

  // Multi-core and sleeping (forces.cpp, "The buffered kernel"; sleep.cpp).
  int nt_ = 1;  // scene.compute.threads
  int nt_run_ =
      1;  // threads of this step's regions: nt_, or 1 for a sleeping bed with few awake (engine.cpp)
  bool sleep_on_ = false;       // scene.sleep.enabled
  bool buffered_ = false;       // nt_ > 1 || sleep_on_: per-pair force buffer + gather
  int pairs_for_rebuild_ = -1;  // nl_.rebuilds() the pair buffers belong to
  bool carried_ = false;        // sleeping: the buffers were carried through the last rebuild
  std::vector<double> carry_scratch_;
  std::vector<double> pfx_, pfy_, pft_;  // force on i (row owner) and F_t of pair k
  std::vector<int32_t> rstart_, rpair_;  // reverse index: pairs k with nbr[k] == j, in row order
  std::vector<double> blk_;              // per-block ledger partials (fixed blocks: order-independent)
  // The slab kernel (forces_slabs.cpp), rebuilt with the list.
  struct SlabPair {     // a pair of a boundary row, evaluated in phase A
    double fx, fy, ft;  // force on i, F_t
    double ln, lt, ls;  // its ledger shares (normal, sticking, sliding)
    int32_t j;          // its neighbour (fixed with the list)
    bool touching;
  };
  bool slabs_ = false;                    // nt_ > 1 && !sleep_on_: the slab kernel
  int slabs_for_rebuild_ = -1;            // nl_.rebuilds() the slabs belong to
  std::vector<int> team_flag_;            // the team step's per-thread flags (step_team.cpp)
  std::vector<double> team_ov_;           // and largest overlaps
  std::vector<int32_t> slab_row_;         // slab s owns rows [slab_row_[s], slab_row_[s+1])
  std::vector<int32_t> brow_, brow_off_;  // boundary rows in row order; their first buffer slot
  std::vector<int32_t> bslab_;            // boundary rows of slab s: brow_[bslab_[s] .. bslab_[s+1])
  std::vector<int32_t> xstart_, xq_;      // cross pairs into slab s (buffer slots, row order)
  std::vector<double> slab_cost_;         // estimated cost of the rows before each block
  std::vector<SlabPair> spair_;           // the boundary rows' pairs
  std::vector<uint8_t> asleep_;           // 1: asleep (walls always)
  std::vector<int32_t> awake_nbrs_;       // awake list neighbours of each particle
  std::vector<double> calm_time_;         // time each grain has stayed calm [t0]
  // The active set (sleep.cpp, "The active set"): ascending index lists,
  // each with its offsets per fixed block (kick blocks start at grain 1,
  // force blocks at row 0), patched from the indices touched since.
  std::vector<int32_t> awake_, awake_blk_;    // awake grains (i >= 1)
  std::vector<int32_t> active_, active_blk_;  // awake, or asleep with awake_nbrs_ > 0 (all particles)
  std::vector<int32_t> touched_awake_, touched_active_, list_scratch_;
  bool awake_full_ = true, active_full_ = true;  // stale beyond patching: rescan
  bool forces_fresh_ = false;                    // the last force phase evaluated every row

  // The vectorised kernel (forces_vector.cpp): the default serial path.
  Kernel kernel_ = Kernel::Auto;
  int vec_for_rebuild_ = -1;                // nl_.rebuilds() the owners belong to
  static constexpr int kChunkPairs = 2048;  // pairs per chunk of the two passes (fits L1/L2)
  int vchunk_ = kChunkPairs;                // kChunkPairs, or the longest row
  std::vector<int32_t> vown_;               // owner (row) of each listed pair
  std::vector<double>
      vbuf_;  // per chunk pair: Fx, Fy, F_t, overlap, d_n, d_t, d_s; recording: r_ij, contact point
};

}  // namespace granular_drag

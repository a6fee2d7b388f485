// Checkpoint and restart (see checkpoint.h).
#include "granular_drag/io/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "checkpoint_check.h"
#include "granular_drag/core/hash.h"
#include "granular_drag/io/file_checks.h"
#include "granular_drag/io/scene_file.h"

namespace granular_drag {

namespace {

// "GDCKPT" + a two-digit version.  02 (this writer) appends the intruder's
// integrated rotation angle (State::intruder_angle) after the load cell; 01
// (before it) is still read, and such a file resumes with the angle 0: the
// angle only orients intruder/pose and the Step / Advance replies' theta, it
// takes no part in the dynamics or the state hash.
constexpr char kMagic[8] = {'G', 'D', 'C', 'K', 'P', 'T', '0', '2'};
constexpr char kMagicV1[8] = {'G', 'D', 'C', 'K', 'P', 'T', '0', '1'};
// "GDCKPT", what every version begins with.
constexpr size_t kMagicFormat = 6;

// Streams the fields to the file through stdio's buffer and sums them on
// the way (the trailing checksum): no copy of the state is held, whatever
// the bed's size (3.6 GB at 2e7 grains).
class Writer {
 public:
  explicit Writer(std::FILE* f) : f_(f) {}
  template <class T>
  void pod(const T& v) {
    raw(&v, sizeof v);
  }
  void raw(const void* p, size_t n) {
    if (n == 0) return;  // an empty vector's data() may be null
    sum = fnv1a(p, n, sum);
    if (std::fwrite(p, 1, n, f_) != n && write_errno == 0) write_errno = errno ? errno : EIO;
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    pod<uint64_t>(v.size());
    raw(v.data(), v.size() * sizeof(T));
  }
  void str(const std::string& s) {
    pod<uint64_t>(s.size());
    raw(s.data(), s.size());
  }
  uint64_t sum = kFnvOffset;
  int write_errno = 0;  // of the first failed write

 private:
  std::FILE* f_;
};

// The load's hook, where there is one: its false is CheckpointCancelled.
void report(const LoadProgress& progress, const char* pass, uint64_t done, uint64_t total,
            const std::string& path) {
  if (progress && !progress(pass, done, total))
    throw CheckpointCancelled("loading checkpoint '" + path + "' was cancelled");
}

// Reads the fields of the file's bytes in place.  Its hook is polled every
// kReadChunkBytes of arrays read (the restore pass).
class Reader {
 public:
  Reader(const char* data, size_t size, const std::string& path, const LoadProgress& progress)
      : data(data), size(size), path(path), progress(progress) {}
  template <class T>
  T pod() {
    T v;
    raw(&v, sizeof v);
    return v;
  }
  void raw(void* p, size_t n) {
    if (n == 0) return;  // an empty vector's data() may be null
    if (n > size - pos) throw CheckpointError("checkpoint '" + path + "' is truncated");
    char* out = static_cast<char*>(p);
    while (n > 0) {  // in chunks, so that the hook is heard within one
      const size_t k = std::min<size_t>(n, kReadChunkBytes);
      std::memcpy(out, data + pos, k);
      out += k;
      pos += k;
      n -= k;
      poll();
    }
  }
  void poll() {
    if (pos - polled < kReadChunkBytes) return;
    polled = pos;
    report(progress, "restoring", pos, size, path);
  }
  template <class T>
  void vec(std::vector<T>& v, size_t expect) {
    const uint64_t n = pod<uint64_t>();
    if (n != expect) throw CheckpointError("checkpoint '" + path + "' is corrupt (array size)");
    if (n > (size - pos) / sizeof(T)) throw CheckpointError("checkpoint '" + path + "' is truncated");
    v.resize(n);
    raw(v.data(), n * sizeof(T));
  }
  std::string str() {
    const uint64_t n = pod<uint64_t>();
    if (n > size) throw CheckpointError("checkpoint '" + path + "' is corrupt (string size)");
    std::string s(n, '\0');
    raw(&s[0], n);
    return s;
  }
  const char* data;
  size_t size;
  std::string path;
  const LoadProgress& progress;
  size_t pos = 0, polled = 0;
};

}  // namespace

// Friend of Engine: reads and writes its private state.
struct CheckpointIO {
  static void write(const Engine& e, Writer& w) {
    const State& s = e.s_;
    w.pod<int32_t>(s.n_grains);
    w.pod<int32_t>(s.n_walls);
    w.pod(s.Lx);
    w.pod(s.Ly);
    w.pod(s.time);
    w.pod(s.step);
    w.pod(s.intruder_image);
    for (const auto* v : {&s.x, &s.y, &s.vx, &s.vy, &s.w, &s.fx, &s.fy, &s.tq, &s.vpx, &s.vpy, &s.wp,
                          &s.radius, &s.inv_mass, &s.inv_inertia, &s.mass})
      w.vec(*v);
    w.vec(s.species);
    // The neighbour list exactly as it is (rows, history, the positions of
    // the last build that time the next rebuild), and the per-pair force
    // buffers of the threaded / sleeping kernel, so the resumed run rebuilds
    // and re-evaluates at the same steps as the original.
    const NeighborList& nl = e.nl_;
    w.vec(nl.start);
    w.vec(nl.nbr);
    w.vec(nl.history);
    w.vec(nl.x_at_build_);
    w.vec(nl.y_at_build_);
    w.pod<int32_t>(nl.rebuilds_);
    const bool buffers =
        e.buffered_ && e.pairs_for_rebuild_ == nl.rebuilds_ && e.pfx_.size() == nl.nbr.size();
    w.pod<uint8_t>(buffers);
    if (buffers) {
      w.vec(e.pfx_);
      w.vec(e.pfy_);
      w.vec(e.pft_);
    }
    // drive, ledger, observables state
    w.pod(static_cast<int32_t>(e.mode_));
    w.pod(e.drag_force_);
    w.pod(e.drive_velocity_);
    w.pod<uint64_t>(e.external_.size());
    for (const auto& x : e.external_) {
      w.pod<int32_t>(x.i);
      w.pod(x.fx);
      w.pod(x.fy);
    }
    w.pod<uint8_t>(e.ledger_on_);
    const EnergyLedger& L = e.ledger_;
    for (double v : {L.initial, L.work_in, L.dissipated_normal, L.dissipated_tangential, L.dissipated_sliding,
                     L.dissipated_bottom, L.dissipated_sleep})
      w.pod(v);
    // sleeping grains (sleep.enabled): who sleeps and how long each has been calm
    w.vec(e.asleep_);
    w.vec(e.calm_time_);
    w.pod(e.max_overlap_seen_);
    w.pod(e.intruder_cfx_);
    w.pod(e.intruder_cfy_);
    w.pod(e.intruder_ctq_);
    w.pod(s.intruder_angle);  // version 02
  }

  // version: 1 or 2 (the magic's digits)
  static std::unique_ptr<Engine> read(Scene scene, Reader& r, int version) {
    State s;
    s.n_grains = r.pod<int32_t>();
    s.n_walls = r.pod<int32_t>();
    s.Lx = r.pod<double>();
    s.Ly = r.pod<double>();
    s.time = r.pod<double>();
    s.step = r.pod<uint64_t>();
    s.intruder_image = r.pod<int64_t>();
    const size_t n = static_cast<size_t>(1 + s.n_grains + s.n_walls);
    if (s.n_grains != scene.grains.n)
      throw CheckpointError("checkpoint '" + r.path + "' does not match its scene");
    if (s.n_walls < 0 || s.n_walls > (1 << 28))
      throw CheckpointError("checkpoint '" + r.path + "' is corrupt (n_walls)");
    // the arrays' size from the header's counts, against the file before any allocation
    if (static_cast<double>(n) * 16 * sizeof(double) > static_cast<double>(r.size))
      throw CheckpointError("checkpoint '" + r.path +
                            "' is truncated: its counts need more bytes than the file has");
    for (auto* v : {&s.x, &s.y, &s.vx, &s.vy, &s.w, &s.fx, &s.fy, &s.tq, &s.vpx, &s.vpy, &s.wp, &s.radius,
                    &s.inv_mass, &s.inv_inertia, &s.mass})
      r.vec(*v, n);
    r.vec(s.species, n);
    const Check c(r.path);
    {
      Scene derived = scene;
      derived.derive();
      validateState(derived, s, c);
    }
    std::unique_ptr<Engine> e(new Engine(std::move(scene), std::move(s), Engine::FromState{}));
    NeighborList& nl = e->nl_;
    {
      const double dmax =
          std::max({e->scene_.derived.d_small, e->scene_.derived.d_large, e->scene_.walls.diameter});
      nl.configure(e->scene_.neighbor.skin, dmax, e->s_);
      r.vec(nl.start, n + 1);
      const uint64_t np = r.pod<uint64_t>();
      r.pos -= sizeof(uint64_t);
      r.vec(nl.nbr, np);
      r.vec(nl.history, np);
      r.vec(nl.x_at_build_, n);
      r.vec(nl.y_at_build_, n);
      nl.rebuilds_ = r.pod<int32_t>();
      nl.built_ = true;
      for (int64_t k = 0; k + 1 < static_cast<int64_t>(nl.start.size()); ++k)
        if (nl.start[k + 1] < nl.start[k])
          throw CheckpointError("checkpoint '" + r.path + "' is corrupt (neighbour rows)");
      c.finite(nl.x_at_build_, "the neighbour list's x at build");
      c.finite(nl.y_at_build_, "the neighbour list's y at build");
      c.finite(nl.history, "a tangential stretch");
      if (nl.start[0] != 0 || static_cast<uint64_t>(nl.start[n]) != np)
        throw CheckpointError("checkpoint '" + r.path + "' is corrupt (neighbour rows)");
      for (uint64_t k = 0; k < np; ++k)
        if (nl.nbr[k] < 0 || static_cast<size_t>(nl.nbr[k]) >= n)
          throw CheckpointError("checkpoint '" + r.path + "' is corrupt (neighbour index)");
      // A half list's rows hold j > i in ascending order (neighbors.h), so a
      // particle paired with itself, a pair listed twice or in both rows
      // (forces counted twice) breaks the order: refused, not integrated.
      const auto badRow = [&](size_t i, const std::string& why) {
        return CheckpointError("checkpoint '" + r.path + "' is corrupt (particle " + std::to_string(i) + why +
                               ")");
      };
      for (size_t i = 0; i + 1 < nl.start.size(); ++i)
        for (int64_t k = nl.start[i]; k < nl.start[i + 1]; ++k) {
          const size_t j = static_cast<size_t>(nl.nbr[k]);
          if (j == i) throw badRow(i, " listed as its own neighbour");
          if (j < i)
            throw badRow(i,
                         " lists " + std::to_string(j) + ": a row holds only higher indices, each pair once");
          if (k > nl.start[i] && nl.nbr[k] <= nl.nbr[k - 1])
            throw badRow(i, " lists " + std::to_string(j) + " twice or out of order");
        }
    }
    const bool buffers = r.pod<uint8_t>() != 0;
    std::vector<double> pfx, pfy, pft;
    if (buffers) {
      r.vec(pfx, nl.nbr.size());
      r.vec(pfy, nl.nbr.size());
      r.vec(pft, nl.nbr.size());
      c.finite(pfx, "pair force x");
      c.finite(pfy, "pair force y");
      c.finite(pft, "pair torque");
    }
    const int32_t mode = r.pod<int32_t>();
    if (mode < static_cast<int32_t>(DriveMode::Force) || mode > static_cast<int32_t>(DriveMode::Held))
      c.fail("drive mode " + std::to_string(mode) + " is not one of force, velocity, held");
    e->mode_ = static_cast<DriveMode>(mode);
    e->drag_force_ = r.pod<double>();
    e->drive_velocity_ = r.pod<double>();
    // finite and bounded (not the keys' ranges: the node's services may set
    // a command outside them, and its checkpoint must still load)
    c.range(e->drag_force_, -1e6, 1e6, "drag force");
    c.range(e->drive_velocity_, -1e6, 1e6, "drive velocity");
    const uint64_t next = r.pod<uint64_t>();
    if (next > n) throw CheckpointError("checkpoint '" + r.path + "' is corrupt (external forces)");
    for (uint64_t k = 0; k < next; ++k) {
      Engine::External x;
      x.i = r.pod<int32_t>();
      x.fx = r.pod<double>();
      x.fy = r.pod<double>();
      if (x.i < 0 || static_cast<size_t>(x.i) >= n)
        c.fail("an external force on particle " + std::to_string(x.i));
      c.finite(x.fx, "external fx");
      c.finite(x.fy, "external fy");
      e->external_.push_back(x);
    }
    e->ledger_on_ = r.pod<uint8_t>() != 0;
    EnergyLedger& L = e->ledger_;
    for (double* v : {&L.initial, &L.work_in, &L.dissipated_normal, &L.dissipated_tangential,
                      &L.dissipated_sliding, &L.dissipated_bottom, &L.dissipated_sleep})
      *v = r.pod<double>(), c.finite(*v, "an energy ledger term");
    std::vector<uint8_t> asleep;
    std::vector<double> calm;
    const uint64_t na = r.pod<uint64_t>();
    r.pos -= sizeof(uint64_t);
    if (na != 0 && na != n) throw CheckpointError("checkpoint '" + r.path + "' is corrupt (sleep state)");
    r.vec(asleep, na);
    const uint64_t nct = r.pod<uint64_t>();
    r.pos -= sizeof(uint64_t);
    if (nct != 0 && nct != n) throw CheckpointError("checkpoint '" + r.path + "' is corrupt (sleep state)");
    r.vec(calm, nct);
    e->max_overlap_seen_ = r.pod<double>();
    e->intruder_cfx_ = r.pod<double>();
    e->intruder_cfy_ = r.pod<double>();
    e->intruder_ctq_ = r.pod<double>();
    c.finite(e->max_overlap_seen_, "largest overlap seen");
    c.range(e->max_overlap_seen_, 0, 1e3, "largest overlap seen");
    c.finite(e->intruder_cfx_, "intruder contact fx");
    c.finite(e->intruder_cfy_, "intruder contact fy");
    c.finite(e->intruder_ctq_, "intruder contact torque");
    // a version 01 file has no angle: the resumed run starts it at 0 (kMagic)
    e->s_.intruder_angle = version >= 2 ? r.pod<double>() : 0.0;
    c.finite(e->s_.intruder_angle, "intruder angle");
    c.finite(calm, "calm time");
    for (uint8_t a : asleep)
      if (a > 1) c.fail("a sleep flag is " + std::to_string(a) + ", not 0 or 1");
    e->initSleep();
    if (e->sleep_on_) {
      if (asleep.size() != n || calm.size() != n)
        throw CheckpointError("checkpoint '" + r.path + "' has no sleep state but its scene sleeps");
      e->asleep_ = asleep;
      e->calm_time_ = calm;
    }
    if (buffers && e->buffered_) {
      // reverse index and awake counts from the restored list; then the
      // stored pair forces, as valid for the current list
      e->pairs_for_rebuild_ = -1;
      e->ensurePairBuffers();
      e->pfx_ = pfx;
      e->pfy_ = pfy;
      e->pft_ = pft;
    }
    return e;
  }
};

// A checkpoint replaces only an earlier checkpoint or an empty file.  The
// node's save_checkpoint takes any path a caller sends: one call had put a
// checkpoint over the bag being recorded (its BAG.active, which rosbag then
// renamed over BAG: the whole recording lost), over the scene file, and
// through /dev/stdout over the node's own log.  Whatever else is there is
// some other program's file, and the caller is told what it begins with.
static void refuseReplacingOtherFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return;  // nothing there (or unreadable: the write's own checks decide)
  char head[sizeof kMagic] = {};
  const ssize_t n = ::read(fd, head, sizeof head);
  ::close(fd);
  if (n <= 0 || (n >= static_cast<ssize_t>(kMagicFormat) && std::memcmp(head, kMagic, kMagicFormat) == 0))
    return;
  std::string begins;
  for (ssize_t i = 0; i < n; ++i) begins += (head[i] >= 32 && head[i] < 127) ? head[i] : '.';
  throw CheckpointError("checkpoint '" + path + "' exists and is not a checkpoint (it begins '" + begins +
                        "'): a checkpoint replaces only an earlier checkpoint or an empty file; remove it "
                        "or choose another path");
}

void saveCheckpoint(const Engine& e, const std::string& scene_yaml, const std::string& given) {
  // Every caller's path is checked here, the node's save_checkpoint requests
  // included: the write goes to path.tmp and is renamed over path, which
  // would replace a device or FIFO (as root, /dev/null) with a regular file,
  // and a symbolic link with a file (so a link is followed to its target).
  // Room for this checkpoint (its estimated size, with a quarter to spare),
  // not the 1 MiB every output's first check asks for: a small bed's
  // checkpoint fits where a bag has filled the disk.  Refused (as on any
  // failure), the file already at path is left as it was.
  std::string path;
  try {
    path = resolveOutputLink(given, "checkpoint");
    checkOutputPath(path, "checkpoint", ".tmp", checkpointBytes(e.state().size(), scene_yaml.size()));
  } catch (const FileError& ex) {
    throw CheckpointError(ex.what());
  }
  refuseReplacingOtherFile(path);
  const std::string tmp = path + ".tmp";
  std::FILE* f = nullptr;
  try {
    f = openTempFile(tmp, "checkpoint");
  } catch (const FileError& ex) {
    throw CheckpointError(ex.what());
  }
  Writer w(f);
  w.raw(kMagic, sizeof kMagic);
  w.str(scene_yaml);
  CheckpointIO::write(e, w);
  const uint64_t sum = w.sum;
  w.pod(sum);
  try {  // flushed, synced and renamed: the name never points at a partial file
    finishTempFile(f, tmp, path, "checkpoint", w.write_errno);
  } catch (const FileError& ex) {
    throw CheckpointError(ex.what());
  }
}

Restored loadCheckpoint(const std::string& path, const LoadProgress& progress) {
  FileBytes file;
  try {
    // a cancel leaves readInputBytes as CheckpointCancelled
    const ReadProgress reading = [&](uint64_t done, uint64_t total) {
      report(progress, "reading", done, total, path);
    };
    file = readInputBytes(path, "checkpoint", kMaxCheckpointBytes, reading, 2.0);  // the file, then the state
  } catch (const FileError& e) {
    throw CheckpointError(e.what());
  }
  const char* buf = file.data.get();
  if (file.size < sizeof kMagic + 8 || std::memcmp(buf, kMagic, kMagicFormat) != 0)
    throw CheckpointError("'" + path + "' is not a granular_drag checkpoint");
  int version = 2;
  if (std::memcmp(buf, kMagicV1, sizeof kMagicV1) == 0)
    version = 1;
  else if (std::memcmp(buf, kMagic, sizeof kMagic) != 0)
    throw CheckpointError("checkpoint '" + path + "' has an unsupported version");
  const size_t body = file.size - 8;
  uint64_t sum, h = kFnvOffset;
  std::memcpy(&sum, buf + body, 8);
  for (size_t at = 0; at < body;) {  // the checksum in chunks (~1 s a GB), the hook between them
    const size_t k = std::min<size_t>(body - at, kReadChunkBytes);
    h = fnv1a(buf + at, k, h);
    at += k;
    report(progress, "checking", at, body, path);
  }
  if (h != sum)
    throw CheckpointError("checkpoint '" + path +
                          "' is corrupt or truncated: its checksum does not match its " +
                          std::to_string(file.size) + " bytes (cut short or edited since it was written)");
  Reader r(buf, body, path, progress);
  char magic[8];
  r.raw(magic, 8);
  Restored out;
  out.scene_yaml = r.str();
  try {
    out.scene = parseSceneYaml(out.scene_yaml, path);
    validateSceneFile(out.scene);
  } catch (const SceneError& e) {
    throw CheckpointError(std::string("checkpoint scene: ") + e.what());
  }
  out.engine = CheckpointIO::read(out.scene.scene, r, version);
  if (r.pos != body) throw CheckpointError("checkpoint '" + path + "' is corrupt (trailing data)");
  report(progress, "restoring", body, body, path);
  return out;
}

// The policy is stated in checkpoint.h.
Resumed resumeRun(const std::string& path, const std::vector<std::string>& overrides,
                  const LoadProgress& progress) {
  Restored r = loadCheckpoint(path, progress);
  Resumed out;
  out.scene = std::move(r.scene);
  const std::string saved = dumpSceneYaml(out.scene);
  for (const std::string& o : overrides) {
    const std::string key = o.substr(0, o.find('='));
    if (key.rfind("run.", 0) == 0 || key.rfind("output.", 0) == 0 || key.rfind("compute.", 0) == 0) {
      applyOverride(out.scene, o);
      continue;
    }
    SceneFile probe = out.scene;
    applyOverride(probe, o);
    if (dumpSceneYaml(probe) != saved)
      throw SceneError(
          key + " = " + o.substr(o.find('=') + 1) +
          " differs from the checkpoint's: a resumed run keeps the checkpoint's physics; only run.*, "
          "output.* and compute.* keys may change");
  }
  validateSceneFile(out.scene);
  out.engine = std::move(r.engine);
  if (out.scene.scene.compute.threads != out.engine->scene().compute.threads)
    out.engine->setThreads(out.scene.scene.compute.threads);
  return out;
}

}  // namespace granular_drag

#include "granular_drag/io/summary.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "granular_drag/io/file_checks.h"

namespace granular_drag {

namespace {
double mean(const std::vector<double>& v, size_t b, size_t e) {
  double s = 0;
  for (size_t i = b; i < e; ++i) s += v[i];
  return e > b ? s / static_cast<double>(e - b) : 0.0;
}
}  // namespace

// The definition is stated in summary.h; scripts/analysis/drag_law.py
// (steady_speed) is the same, step for step.
SteadyStats steadyState(const std::vector<double>& t, const std::vector<double>& v, double transient) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  SteadyStats r;
  r.mean = r.stderr_ = r.transient = nan;
  const size_t n = v.size();
  if (n == 0) return r;
  size_t first = 0;
  if (transient >= 0) {
    while (first < n && t[first] < transient) ++first;
    if (first >= n) first = n - 1;
  } else {
    // MSER-5 on batch means of 5 samples.
    const size_t nb = n / 5;
    if (nb >= 4) {
      std::vector<double> bm(nb);
      for (size_t k = 0; k < nb; ++k) bm[k] = mean(v, 5 * k, 5 * k + 5);
      // The deviations of every tail bm[d..nb) in one pass from the end
      // (Welford's update, one batch mean at a time): O(nb), where a
      // two-pass sum per d was O(nb^2), ~20 s for 1e6 samples.  Walking
      // down, `<=` keeps the smallest d on a tie.
      double best = std::numeric_limits<double>::infinity();
      size_t best_d = 0;
      double mu = 0, ss = 0;
      for (size_t d = nb; d-- > 0;) {
        const size_t m = nb - d;
        const double dev = bm[d] - mu;
        mu += dev / static_cast<double>(m);
        ss += dev * (bm[d] - mu);
        if (d > nb / 2) continue;
        const double crit = ss / (static_cast<double>(m) * m);
        if (crit <= best) {
          best = crit;
          best_d = d;
        }
      }
      first = 5 * best_d;
    }
  }
  r.transient = t[first];
  r.samples = n - first;
  r.mean = mean(v, first, n);
  const size_t batches = std::min<size_t>(20, r.samples);
  if (batches >= 2) {
    const size_t len = r.samples / batches;
    std::vector<double> c(batches);
    for (size_t k = 0; k < batches; ++k) c[k] = mean(v, first + k * len, first + (k + 1) * len);
    const double cbar = mean(c, 0, batches);  // over whole batches
    double ss = 0;
    for (size_t k = 0; k < batches; ++k) ss += (c[k] - cbar) * (c[k] - cbar);
    r.stderr_ = std::sqrt(ss / static_cast<double>(batches - 1) / static_cast<double>(batches));
  }
  return r;
}

namespace {
// Length of the valid UTF-8 sequence at s[i] (1..4), or 0 if it is not one
// (a stray continuation byte, a truncated or overlong sequence, a surrogate,
// a code point above U+10FFFF).
size_t utf8Length(const std::string& s, size_t i) {
  const auto b = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  if (c < 0x80) return 1;
  size_t n;
  uint32_t cp;
  if ((c & 0xE0) == 0xC0)
    n = 2, cp = c & 0x1F;
  else if ((c & 0xF0) == 0xE0)
    n = 3, cp = c & 0x0F;
  else if ((c & 0xF8) == 0xF0)
    n = 4, cp = c & 0x07;
  else
    return 0;
  if (i + n > s.size()) return 0;
  for (size_t k = 1; k < n; ++k) {
    if ((b(i + k) & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (b(i + k) & 0x3F);
  }
  static const uint32_t kMin[5] = {0, 0, 0x80, 0x800, 0x10000};
  if (cp < kMin[n] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}
}  // namespace

// Bytes that are not UTF-8 (a path can hold any byte but '/' and NUL) are
// written as \\xHH (an escaped backslash, x, two hex digits): the JSON stays
// valid and names the byte.
std::string jsonEscape(const std::string& s) {
  std::string o = "\"";
  for (size_t i = 0; i < s.size();) {
    const char c = s[i];
    const size_t n = utf8Length(s, i);
    if (n == 0) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\\\x%02x", static_cast<unsigned char>(c));
      o += buf;
      ++i;
      continue;
    }
    if (n > 1) {
      o.append(s, i, n);
      i += n;
      continue;
    }
    ++i;
    switch (c) {
      case '"':
        o += "\\\"";
        break;
      case '\\':
        o += "\\\\";
        break;
      case '\n':
        o += "\\n";
        break;
      case '\t':
        o += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          o += buf;
        } else {
          o += c;
        }
    }
  }
  return o + "\"";
}

void JsonObject::num(const std::string& k, double v) {
  if (!std::isfinite(v)) {
    items_.emplace_back(k, "null");  // JSON has no NaN/inf
    return;
  }
  // the shortest text that reads back to the same double (so a reader gets
  // exactly the tool's number: tests/tools compares it with the analysis')
  char buf[32];
  for (int prec = 12; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  items_.emplace_back(k, buf);
}
void JsonObject::boolean(const std::string& k, bool v) { items_.emplace_back(k, v ? "true" : "false"); }
void JsonObject::str(const std::string& k, const std::string& v) { items_.emplace_back(k, jsonEscape(v)); }
void JsonObject::raw(const std::string& k, const std::string& j) { items_.emplace_back(k, j); }

std::string JsonObject::text() const {
  std::string o = "{\n";
  for (size_t i = 0; i < items_.size(); ++i) {
    o += "  " + jsonEscape(items_[i].first) + ": " + items_[i].second;
    o += i + 1 < items_.size() ? ",\n" : "\n";
  }
  return o + "}\n";
}

void JsonObject::writeAtomically(const std::string& path) const {
  const std::string tmp = path + ".tmp";
  std::FILE* f = openTempFile(tmp, "summary");
  const std::string t = text();
  const bool ok = std::fwrite(t.data(), 1, t.size(), f) == t.size();
  finishTempFile(f, tmp, path, "summary", ok ? 0 : (errno ? errno : EIO));  // FileError: no partial summary
}

double lastHalfSpeed(const std::vector<double>& t, const std::vector<double>& x) {
  if (t.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  const double mid = 0.5 * (t.front() + t.back());
  size_t k = 0;
  while (k + 1 < t.size() && t[k] < mid) ++k;
  return t.back() > t[k] ? (x.back() - x[k]) / (t.back() - t[k]) : std::numeric_limits<double>::quiet_NaN();
}

std::vector<ScheduleSegment> scheduleSegments(const DriveSchedule& s, double t_end,
                                              const std::vector<double>& t, const std::vector<double>& x,
                                              const std::vector<double>& v, double move_distance) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> starts;
  if (s.knots.empty() || s.knots.front().t > 0) starts.push_back(0.0);
  for (const ScheduleKnot& k : s.knots) starts.push_back(k.t);
  std::vector<ScheduleSegment> out;
  size_t i = 0;  // samples are in time order: one pass
  for (size_t k = 0; k < starts.size() && starts[k] < t_end; ++k) {
    ScheduleSegment g;
    g.t_start = starts[k];
    g.t_end = k + 1 < starts.size() ? std::min(starts[k + 1], t_end) : t_end;
    // the force just after the start and just before the end
    g.force_start = s.forceAt(g.t_start);
    g.force_end = s.linear ? s.forceAt(g.t_end) : g.force_start;
    while (i < t.size() && t[i] < g.t_start) ++i;
    const size_t b = i;
    while (i < t.size() && t[i] < g.t_end) ++i;
    const size_t e = i;
    g.samples = e - b;
    g.x_start = e > b ? x[b] : nan;
    g.x_end = e > b ? x[e - 1] : nan;
    const double mid = 0.5 * (g.t_start + g.t_end);
    double sum = 0;
    size_t n = 0;
    g.t_move = g.force_move = nan;
    for (size_t j = b; j < e; ++j) {
      if (t[j] >= mid) {
        sum += v[j];
        ++n;
      }
      if (std::isnan(g.t_move) && x[j] - g.x_start >= move_distance) {
        g.t_move = t[j];
        g.force_move = s.forceAt(t[j]);
      }
    }
    g.late_speed = n > 0 ? sum / static_cast<double>(n) : nan;
    out.push_back(g);
  }
  return out;
}

std::string scheduleSegmentsJson(const std::vector<ScheduleSegment>& segs) {
  std::string out = "[";
  for (size_t k = 0; k < segs.size(); ++k) {
    const ScheduleSegment& g = segs[k];
    JsonObject j;
    j.num("t_start", g.t_start);
    j.num("t_end", g.t_end);
    j.num("force_start", g.force_start);
    j.num("force_end", g.force_end);
    j.num("x_start", g.x_start);
    j.num("x_end", g.x_end);
    j.num("late_speed", g.late_speed);
    j.num("t_move", g.t_move);
    j.num("force_move", g.force_move);
    j.num("samples", static_cast<double>(g.samples));
    std::string txt = j.text();
    while (!txt.empty() && (txt.back() == '\n' || txt.back() == ' ')) txt.pop_back();
    out += (k ? ", " : "") + txt;
  }
  return out + "]";
}

}  // namespace granular_drag

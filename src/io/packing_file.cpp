// The packing's text file (see packing_file.h).
#include "granular_drag/io/packing_file.h"

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "granular_drag/io/file_checks.h"

namespace granular_drag {

void writePackingFile(const State& s, double dt, const std::string& path, const std::function<bool()>& stop) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = openTempFile(tmp, "packing file");
  std::fprintf(f, "# granular_drag packing: Lx %.17g Ly %.17g n_grains %d n_walls %d dt %.17g\n", s.Lx, s.Ly,
               s.n_grains, s.n_walls, dt);
  std::fprintf(f, "# index species diameter mass x y\n");
  for (int i = 0; i < s.size(); ++i) {
    if (i % kPackingPollLines == 0 && stop && stop()) {
      discardTempFile(f, tmp);
      throw PackingFileCancelled("writing packing file '" + path + "' was stopped");
    }
    std::fprintf(f, "%d %d %.17g %.17g %.17g %.17g\n", i, s.species[i], 2 * s.radius[i], s.mass[i], s.x[i],
                 s.y[i]);
  }
  finishTempFile(f, tmp, path, "packing file", std::ferror(f) ? (errno ? errno : EIO) : 0);
}

}  // namespace granular_drag

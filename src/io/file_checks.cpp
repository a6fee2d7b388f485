// Input and output file checks (see file_checks.h).
#include "granular_drag/io/file_checks.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace granular_drag {

namespace {

std::string kindOf(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

std::string mib(uint64_t b) { return std::to_string(b >> 20) + " MiB"; }

std::string dirOf(const std::string& path) {
  auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

}  // namespace

double memAvailableBytes() {
  std::FILE* f = std::fopen("/proc/meminfo", "r");
  if (!f) return NAN;
  char key[64];
  double kb;
  double out = NAN;
  while (std::fscanf(f, "%63s %lf kB", key, &kb) == 2)
    if (std::strcmp(key, "MemAvailable:") == 0) {
      out = kb * 1024;
      break;
    }
  std::fclose(f);
  return out;
}

FileBytes readInputBytes(const std::string& path, const char* what, uint64_t max_bytes,
                         const ReadProgress& progress, double memory_per_byte) {
  const std::string name = std::string(what) + " '" + path + "'";
  if (path.empty()) throw FileError(std::string(what) + ": the path is empty");
  // O_NONBLOCK: opening a FIFO with no writer returns at once instead of
  // blocking; the type check below then refuses it.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) throw FileError(name + " cannot be read: " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st;
  if (::fstat(fd, &st) != 0) throw FileError(name + " cannot be read: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw FileError(name + " is " + kindOf(st.st_mode) + ", not a regular file");
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  if (size > max_bytes)
    throw FileError(name + " is " + mib(size) + ": larger than the limit of " + mib(max_bytes) + " for a " +
                    what);
  const double avail = memAvailableBytes();
  if (static_cast<double>(size) * memory_per_byte > avail)  // NaN (no /proc): not refused
    throw FileError(name + " is " + mib(size) + " and needs ~" +
                    mib(static_cast<uint64_t>(static_cast<double>(size) * memory_per_byte)) +
                    " of memory: more than the " + mib(static_cast<uint64_t>(avail)) +
                    " this machine has available");
  // back to blocking reads for a regular file (O_NONBLOCK has no effect on
  // one, cleared for clarity)
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  // Not zero-filled first (as a string's or vector's resize would): each
  // page is touched once, by the read that fills it.
  FileBytes out;
  out.data.reset(new char[std::max<uint64_t>(size, 1)]);
  size_t got = 0;
  while (got < size) {
    const size_t ask = std::min<size_t>(size - got, kReadChunkBytes);
    const ssize_t n = ::read(fd, out.data.get() + got, ask);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw FileError(name + " cannot be read: " + std::strerror(errno));
    }
    if (n == 0) break;  // shrank while reading
    got += static_cast<size_t>(n);
    if (progress) progress(got, size);
  }
  out.size = got;
  char extra;
  if (got == size && ::read(fd, &extra, 1) > 0)  // grew while reading
    throw FileError(name + " changed while it was read");
  return out;
}

std::string readInputFile(const std::string& path, const char* what, uint64_t max_bytes) {
  const FileBytes b = readInputBytes(path, what, max_bytes);
  return std::string(b.data.get(), b.size);
}

void finishTempFile(std::FILE* f, const std::string& tmp, const std::string& path, const char* what,
                    int write_errno) {
  int why = write_errno;
  if (why == 0 && (std::fflush(f) != 0 || ::fsync(fileno(f)) != 0)) why = errno;
  if (std::fclose(f) != 0 && why == 0) why = errno;
  if (why != 0) {
    std::remove(tmp.c_str());  // no partial file left behind
    throw FileError(std::string("writing ") + what + " '" + tmp + "' failed: " + std::strerror(why) +
                    " (disk full?)");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    why = errno;
    std::remove(tmp.c_str());
    throw FileError("cannot rename '" + tmp + "' to '" + path + "': " + std::strerror(why));
  }
}

void discardTempFile(std::FILE* f, const std::string& tmp) {
  std::fclose(f);
  std::remove(tmp.c_str());
}

int openOutputFd(const std::string& path, const std::string& what) {
  const std::string name = what + " '" + path + "'";
  // A symbolic link or a second name of another file (a hard link) left or
  // planted where this file is written: the name is removed, not followed,
  // so the file it leads to is left as it was and this one is written.
  if (struct stat ls;
      ::lstat(path.c_str(), &ls) == 0 && (S_ISLNK(ls.st_mode) || (S_ISREG(ls.st_mode) && ls.st_nlink > 1)))
    ::unlink(path.c_str());
  // O_NONBLOCK: a FIFO without a reader fails (ENXIO) instead of waiting
  // for one forever; O_NOFOLLOW: a link planted since fails (ELOOP);
  // nothing is emptied (no O_TRUNC) before the type and the link count are
  // checked
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_NONBLOCK | O_NOFOLLOW | O_CLOEXEC, 0666);
  if (fd < 0) {
    const int e = errno;
    struct stat st;
    if (::lstat(path.c_str(), &st) == 0 && S_ISLNK(st.st_mode))
      throw FileError(
          "cannot write " + name +
          ": it is a symbolic link, and a file written first is never written through one (remove "
          "it)");
    if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
      throw FileError("cannot write " + name + ": it exists and is " + kindOf(st.st_mode) +
                      ", not a regular file (remove it)");
    throw FileError("cannot write " + name + ": " + std::strerror(e));
  }
  struct stat st;
  if (::fstat(fd, &st) != 0) {
    const int e = errno;
    ::close(fd);
    throw FileError("cannot write " + name + ": " + std::strerror(e));
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    throw FileError("cannot write " + name + ": it exists and is " + kindOf(st.st_mode) +
                    ", not a regular file (remove it)");
  }
  if (st.st_nlink > 1) {
    ::close(fd);
    throw FileError("cannot write " + name + ": it is a hard link (" + std::to_string(st.st_nlink) +
                    " names), and emptying it would empty the other file too (remove it)");
  }
  if (::ftruncate(fd, 0) != 0 || ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK) != 0) {
    const int e = errno;
    ::close(fd);
    throw FileError("cannot write " + name + ": " + std::strerror(e));
  }
  return fd;
}

std::FILE* openTempFile(const std::string& tmp, const char* what) {
  const int fd = openOutputFd(tmp, what);
  std::FILE* f = ::fdopen(fd, "w");
  if (!f) {
    const int e = errno;
    ::close(fd);
    throw FileError("cannot write " + std::string(what) + " '" + tmp + "': " + std::strerror(e));
  }
  return f;
}

std::string resolveOutputLink(const std::string& path, const char* what) {
  struct stat st;
  if (path.empty() || ::lstat(path.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return path;
  std::error_code ec;
  const std::filesystem::path target = std::filesystem::canonical(path, ec);
  if (ec)
    throw FileError(std::string(what) + " '" + path + "' is a symbolic link that leads to no file (" +
                    ec.message() + "): name the file itself");
  return target.string();
}

bool sameFile(const std::string& a, const std::string& b) {
  struct stat sa, sb;
  if (::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0)
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  std::error_code ea, eb;
  const auto ca = std::filesystem::weakly_canonical(absolutePath(a), ea);
  const auto cb = std::filesystem::weakly_canonical(absolutePath(b), eb);
  return !ea && !eb && ca == cb;
}

void checkOutputPath(const std::string& path, const char* what, const char* staging, uint64_t need_bytes) {
  const std::string name = std::string(what) + " '" + path + "'";
  if (staging && *staging) {
    const std::string s = path + staging;
    struct stat st;
    if (::lstat(s.c_str(), &st) == 0) {
      if (!S_ISREG(st.st_mode))
        throw FileError(name + " cannot be written: '" + s + "', where it is written first, exists and is " +
                        (S_ISLNK(st.st_mode) ? std::string("a symbolic link") : kindOf(st.st_mode)) +
                        ", not a regular file (remove it)");
    } else if (errno != ENOENT) {  // e.g. a name that is one suffix too long (ENAMETOOLONG)
      throw FileError(name + " cannot be written: '" + s +
                      "', where it is written first: " + std::strerror(errno));
    }
  }
  if (path.empty()) throw FileError(std::string(what) + ": the path is empty");
  if (path.back() == '/') throw FileError(name + " names a directory, not a file");
  struct stat st;
  if (::stat(path.c_str(), &st) == 0) {
    if (!S_ISREG(st.st_mode))
      throw FileError(name + " exists and is " + kindOf(st.st_mode) + ", not a regular file");
  } else if (errno != ENOENT) {
    throw FileError(name + " cannot be written: " + std::strerror(errno));
  }
  const std::string dir = dirOf(path);
  if (::stat(dir.c_str(), &st) != 0)
    throw FileError(name + " cannot be written: its directory '" + dir + "' " +
                    (errno == ENOENT ? "does not exist" : std::strerror(errno)));
  if (!S_ISDIR(st.st_mode)) throw FileError(name + " cannot be written: '" + dir + "' is not a directory");
  // A probe file in the directory: access(W_OK) says yes to root on /proc
  // and says nothing of a read-only mount.
  const std::string probe = dir + "/.granular_drag_probe." + std::to_string(::getpid());
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    if (errno != EEXIST)
      throw FileError(name + " cannot be written: no file can be created in '" + dir + "' (" +
                      std::strerror(errno) + ")");
  } else {
    ::close(fd);
    ::unlink(probe.c_str());
  }
  struct statvfs fs;
  if (::statvfs(dir.c_str(), &fs) == 0) {
    const uint64_t room = static_cast<uint64_t>(fs.f_bavail) * fs.f_frsize;
    if (room < need_bytes)
      throw FileError(name + " cannot be written: " + std::to_string(room >> 10) + " KiB free in '" + dir +
                      "', less than " +
                      (need_bytes == kMinFreeBytes
                           ? "the minimum of " + mib(kMinFreeBytes)
                           : "the ~" + std::to_string((need_bytes + 1023) >> 10) + " KiB it needs"));
  }
}

std::string absolutePath(const std::string& path) {
  if (path.empty() || path[0] == '/') return path;
  std::error_code ec;
  const std::filesystem::path p = std::filesystem::absolute(path, ec);
  return ec ? path : p.lexically_normal().string();
}

}  // namespace granular_drag

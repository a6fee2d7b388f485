"""What the project's Python commands (scripts/, bench/, examples/) check
before any work: inputs that exist and are what they should be, outputs
that can be written, names that stay inside their folder, numbers in range.
Plain Python, no ROS import.  Each check stops through ``ArgumentParser.error``
(exit status 2, the usage line, then ``prog: error: <what> '<path>' ...``),
as the headless tool does for its own options, so a typo costs a message,
not a traceback, a silent success or an hour of failed runs.  And two
conventions of their work: ``interruptible`` (Ctrl-C ends a command with
one line, not a traceback) and ``write_whole`` (a result file is written
whole or not at all).
"""
import math
import os
import signal
import sys

# Large enough for any results.json or summary this project writes; what is
# larger is not one of them (and is not read into memory).
MAX_INPUT_BYTES = 256 * 1024 * 1024


def kind_of(path):
    """What path is when it is no regular file ("a folder", "not a regular
    file (a device, FIFO or socket)"); None for a regular file or nothing."""
    if os.path.isdir(path):
        return "a folder"
    if os.path.exists(path) and not os.path.isfile(path):
        return "not a regular file (a device, FIFO or socket)"
    return None


def folder_in(ap, path, what):
    """An existing folder to read."""
    if not os.path.exists(path):
        ap.error("%s '%s' does not exist" % (what, path))
    if not os.path.isdir(path):
        ap.error("%s '%s' is not a folder" % (what, path))
    if not os.access(path, os.R_OK | os.X_OK):
        ap.error("%s '%s' cannot be read (permissions)" % (what, path))
    return path


def file_in(ap, path, what, max_bytes=MAX_INPUT_BYTES):
    """An existing regular file to read, of a sane size."""
    if not os.path.exists(path):
        ap.error("%s '%s' does not exist" % (what, path))
    kind = kind_of(path)
    if kind:
        ap.error("%s '%s' is %s" % (what, path, kind))
    if not os.access(path, os.R_OK):
        ap.error("%s '%s' cannot be read (permissions)" % (what, path))
    size = os.path.getsize(path)
    if size > max_bytes:
        ap.error("%s '%s' is %d bytes, above the %d this command reads" % (what, path, size, max_bytes))
    return path


def seed(ap, v, what):
    """A seed the rig takes: [0, 2^64 - 1] (one beyond failed in the service
    call, after the rig had been touched)."""
    if not 0 <= v <= 2 ** 64 - 1:
        ap.error("%s = %d is out of range: valid [0, 2^64 - 1]" % (what, v))


def file_out(ap, path, what):
    """A file to (over)write: its folder exists and is writable, and the path
    is not a folder or a device."""
    kind = kind_of(path)
    if kind:
        ap.error("%s '%s' is %s" % (what, path, kind))
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        ap.error("%s '%s' cannot be written: its folder '%s' does not exist" % (what, path, parent))
    if os.path.exists(path):
        try:  # opened for appending and closed: nothing in it changes
            open(path, "a").close()
        except OSError as e:
            ap.error("%s '%s' cannot be written (%s)" % (what, path, e.strerror or e))
    else:
        _probe(ap, parent, "%s '%s' cannot be written" % (what, path))
    return path


def _probe(ap, folder, said):
    """A file made and removed in folder: access(2) says yes to root on /proc
    and /sys and says nothing of a read-only mount, where the write at the
    end of the work would fail (as the headless tool's own check does)."""
    probe = os.path.join(folder, ".granular_drag_probe.%d" % os.getpid())
    try:
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        os.unlink(probe)
    except FileExistsError:
        pass  # another process's probe: the folder takes files
    except OSError as e:
        ap.error("%s: no file can be created in '%s' (%s)" % (said, folder, e.strerror or e))


def folder_out(ap, path, what):
    """A folder to write into, made (with its parents) if it is missing."""
    if os.path.exists(path) and not os.path.isdir(path):
        ap.error("%s '%s' exists and is not a folder" % (what, path))
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as e:
        ap.error("%s '%s' cannot be made: %s" % (what, path, e.strerror or e))
    _probe(ap, path, "%s '%s' cannot be written" % (what, path))
    return path


def plain_name(ap, name, what):
    """A name used as one folder: no separators, not '.' or '..', not empty."""
    if not name or name in (".", "..") or os.sep in name or (os.altsep and os.altsep in name):
        ap.error("%s '%s' must be a plain name (one folder: no '/', not '.' or '..')" % (what, name))
    return name


def at_least(ap, value, lo, what):
    """A number >= lo, finite (NaN compares false with everything, so it is
    refused by name here, not passed on)."""
    if value is not None and not (value >= lo and math.isfinite(value)):
        ap.error("%s = %s is out of range: valid >= %s, finite" % (what, value, lo))
    return value


def positive(ap, value, what):
    """A number > 0, finite (a duration, a rate, a speed: inf is no more one
    than NaN)."""
    if value is not None and not (value > 0 and math.isfinite(value)):
        ap.error("%s = %s is out of range: valid > 0, finite" % (what, value))
    return value


def finite(ap, value, what):
    """Any finite number (a signed speed)."""
    if value is not None and not math.isfinite(value):
        ap.error("%s = %s is out of range: valid a finite number" % (what, value))
    return value


def executable(ap, path, what, hint="build first"):
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        ap.error("%s '%s' is not an executable (%s)" % (what, path, hint))
    return path


# Set when SIGTERM (kill, systemd) ended the command: unlike a terminal's
# Ctrl-C it reached this process alone, so what it started must be told.
terminated = False


def _on_term(signum, frame):
    global terminated
    terminated = True
    raise KeyboardInterrupt


def was_terminated():
    """Whether SIGTERM (not a terminal's Ctrl-C) raised the KeyboardInterrupt."""
    return terminated


def stop_on_sigterm():
    """SIGTERM as Ctrl-C: a KeyboardInterrupt (``terminated`` set), so that
    the command's own Ctrl-C handling stops what it started and cleans up
    (SIGTERM's default ended it at once, its children and staging folders
    left behind).  From the main thread."""
    signal.signal(signal.SIGTERM, _on_term)


def interruptible(main, prog, kept):
    """main()'s exit status; Ctrl-C (SIGINT: KeyboardInterrupt) or SIGTERM
    ends the command with one line saying what it keeps and status 130, as
    the headless tool does, instead of a traceback.  ``kept`` is that:
    "nothing written: results.json is written at the end", "complete runs
    are kept: rerun to resume"."""
    stop_on_sigterm()
    try:
        return main()
    except KeyboardInterrupt:
        sys.stderr.write("\n%s: interrupted (%s)\n" % (prog, kept))
        return 130


def savefig_whole(fig, path, **kw):
    """``fig.savefig(path, **kw)`` whole or not at all: into a temporary file
    beside it (the same extension, which picks the format), renamed over it
    once written; on any failure (a full disk, Ctrl-C) the temporary file is
    removed and the exception goes on, and ``path`` is as it was."""
    root, ext = os.path.splitext(path)
    tmp = "%s.tmp%d%s" % (root, os.getpid(), ext)
    try:
        fig.savefig(tmp, **kw)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def strict_json(o):
    """o with NaN and inf as None, numpy scalars as Python numbers and keys
    as strings, so that json.dumps(..., allow_nan=False) writes strict JSON
    (NaN and Infinity are not JSON)."""
    if isinstance(o, dict):
        return {str(k): strict_json(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [strict_json(v) for v in o]
    if type(o).__module__ == "numpy" and getattr(o, "ndim", None) == 0:  # a numpy scalar
        o = o.item()
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    return o


def write_whole(path, text, prog):
    """Writes ``text`` to ``path`` whole or not at all: into a temporary file
    beside it, flushed to the disk, then renamed over it, so that a full disk,
    a Ctrl-C or a kill leaves the earlier file (or none), never a cut one.
    A write that fails ends the command with one line and status 3 (the
    headless tool's status for an output it cannot write)."""
    tmp = "%s.tmp%d" % (path, os.getpid())
    try:
        with open(tmp, "w", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if not isinstance(e, OSError):
            raise
        sys.stderr.write("%s: cannot write '%s': %s (nothing of it was written; a file of that name from before "
                         "is left as it was)\n" % (prog, path, e.strerror or e))
        sys.exit(3)

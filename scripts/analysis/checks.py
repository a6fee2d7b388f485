"""The option checks of every command (see python/granular_drag/checks.py,
their one implementation, which the examples use through the installed
package).  Loaded here from its file, not imported as granular_drag.checks:
the analysis runs without a ROS environment, and a second granular_drag
package on sys.path would shadow the devel space's (its msg and srv)."""
import importlib.util
import os

_PATH = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                     "python", "granular_drag", "checks.py")
_spec = importlib.util.spec_from_file_location("granular_drag_checks", _PATH)
_impl = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_impl)

folder_in, file_in, file_out, folder_out = _impl.folder_in, _impl.file_in, _impl.file_out, _impl.folder_out
plain_name, at_least, positive, executable = _impl.plain_name, _impl.at_least, _impl.positive, _impl.executable
finite = _impl.finite
MAX_INPUT_BYTES, interruptible, kind_of = _impl.MAX_INPUT_BYTES, _impl.interruptible, _impl.kind_of
write_whole, savefig_whole = _impl.write_whole, _impl.savefig_whole
stop_on_sigterm, was_terminated, strict_json = _impl.stop_on_sigterm, _impl.was_terminated, _impl.strict_json

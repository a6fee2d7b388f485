// The bounds a YAML text must keep before YAML::Load builds its tree
// (internal to src/io/scene_file.cpp): a pre-scan of the text as a stream
// of parser events, with no node tree, no alias expansion and constant
// memory.  A scene file is one document of ~60 scalars two levels deep
// with no anchors, so the bounds are generous for it, and they make an
// alias bomb or a huge document a quick refusal.
#pragma once

#include <string>

namespace granular_drag {

// Throws SceneError naming origin, the line and the bound passed (depth,
// nodes, anchors and aliases, more than one document, invalid YAML).
void scanYaml(const std::string& text, const std::string& origin);

// " (line N is indented with a tab: ...)" for the first line up to
// error_line (0-based, YAML::Mark::line) that is, else "": yaml-cpp's own
// message for a tab ("illegal map value") does not say so.
std::string yamlTabHint(const std::string& text, int error_line);

}  // namespace granular_drag

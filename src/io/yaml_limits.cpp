// See yaml_limits.h.
#include "yaml_limits.h"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <sstream>

#include "granular_drag/io/scene_file.h"

namespace granular_drag {

namespace {

constexpr int kMaxScanDepth = 8;
constexpr long kMaxNodes = 10000;
constexpr long kMaxAliases = 64;

class ScanLimits : public YAML::EventHandler {
 public:
  explicit ScanLimits(std::string origin) : origin_(std::move(origin)) {}
  void OnDocumentStart(const YAML::Mark&) override {}
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& m, YAML::anchor_t a) override { node(m, a); }
  void OnAlias(const YAML::Mark& m, YAML::anchor_t) override {
    if (++aliases_ > kMaxAliases)
      fail(m, "more than " + std::to_string(kMaxAliases) + " aliases (*name): refused (an alias bomb?)");
    node(m, 0);
  }
  void OnScalar(const YAML::Mark& m, const std::string&, YAML::anchor_t a, const std::string&) override {
    node(m, a);
  }
  void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t a,
                       YAML::EmitterStyle::value) override {
    open(m, a);
  }
  void OnSequenceEnd() override { --depth_; }
  void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t a,
                  YAML::EmitterStyle::value) override {
    open(m, a);
  }
  void OnMapEnd() override { --depth_; }

 private:
  [[noreturn]] void fail(const YAML::Mark& m, const std::string& what) {
    throw SceneError(origin_ + ": line " + std::to_string(m.line + 1) + ": " + what);
  }
  void node(const YAML::Mark& m, YAML::anchor_t a) {
    if (a != 0 && ++aliases_ > kMaxAliases)
      fail(m, "more than " + std::to_string(kMaxAliases) + " anchors and aliases: refused");
    if (++nodes_ > kMaxNodes)
      fail(m, "more than " + std::to_string(kMaxNodes) + " YAML nodes: not a scene file");
  }
  void open(const YAML::Mark& m, YAML::anchor_t a) {
    node(m, a);
    if (++depth_ > kMaxScanDepth)
      fail(m, "nesting deeper than " + std::to_string(kMaxScanDepth) + " levels: not a scene file");
  }
  std::string origin_;
  int depth_ = 0;
  long nodes_ = 0, aliases_ = 0;
};

}  // namespace

// yaml-cpp reports a tab in an indentation as "illegal map value" or the
// like, a line or two on: name the first line, up to the error's, that is
// indented with a tab (YAML indents with spaces only).
std::string yamlTabHint(const std::string& text, int error_line) {
  size_t pos = 0;
  for (int line = 0; line <= error_line && pos < text.size(); ++line) {
    const size_t end = std::min(text.find('\n', pos), text.size());
    const size_t lead = text.find_first_not_of(' ', pos);
    if (lead < end && text[lead] == '\t')
      return " (line " + std::to_string(line + 1) + " is indented with a tab: YAML indents with spaces only)";
    pos = end + 1;
  }
  return "";
}

void scanYaml(const std::string& text, const std::string& origin) {
  std::istringstream in(text);
  YAML::Parser parser(in);
  ScanLimits limits(origin);
  try {
    if (parser.HandleNextDocument(limits) && parser.HandleNextDocument(limits))
      throw SceneError(origin + ": more than one YAML document: a scene file is one");
  } catch (const YAML::Exception& e) {
    throw SceneError(origin + ": not valid YAML: " + e.what() + yamlTabHint(text, e.mark.line));
  }
}

}  // namespace granular_drag

// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/output_paths.hpp"

#include <filesystem>
#include <system_error>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav {

namespace fs = std::filesystem;

std::string fileNameComponentProblem(const std::string& name) {
  if (name.empty()) return "is empty";
  if (name.size() > kMaxFileNameComponentBytes) {
    return "is " + std::to_string(name.size()) + " bytes, more than " + std::to_string(kMaxFileNameComponentBytes);
  }
  for (const char ch : name) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '/' || c == '\\') return "holds a path separator";
    if (c < 0x20 || c > 0x7e) return "holds a byte that is not printable ASCII";
  }
  if (name.find_first_not_of('.') == std::string::npos) return "is made of dots only (\".\" and \"..\" name other folders)";
  return "";
}

void requireFileNameComponent(const std::string& name, const std::string& where) {
  const std::string problem = fileNameComponentProblem(name);
  if (!problem.empty()) {
    throw InvalidArgument(where + " = \"" + shortPrefix(name, 60) + "\": " + problem +
                          ", so it cannot name a file (it must be 1 to " + std::to_string(kMaxFileNameComponentBytes) +
                          " printable characters without / or \\)");
  }
}

namespace {

// Whether `path` is `folder` followed by at least one more component (both normalised, absolute).
bool strictlyInside(const fs::path& folder, const fs::path& path) {
  auto p = path.begin();
  for (const fs::path& f : folder) {
    if (f.empty()) continue;  // the empty last component of "dir/"
    if (p == path.end() || f != *p) return false;
    ++p;
  }
  for (; p != path.end(); ++p) {
    if (!p->empty()) return true;
  }
  return false;
}

fs::path resolved(const fs::path& path) {
  std::error_code error;
  fs::path out = fs::weakly_canonical(fs::absolute(path), error);
  if (error) out = fs::absolute(path);
  return out.lexically_normal();
}

}  // namespace

std::string pathUnder(const std::string& folder, const std::string& relative) {
  const fs::path rel = fs::path(relative).lexically_normal();
  const fs::path joined = fs::path(folder) / rel;
  auto refuse = [&](const std::string& why) {
    throw InvalidArgument(shortPrefix(joined.string(), 300) + ": " + why + " (the output folder is " +
                          shortPrefix(folder, 200) + "); an input named a path outside it");
  };
  if (relative.empty() || rel.has_root_path() || rel.has_root_name()) refuse("not a path relative to its folder");
  if (!rel.empty() && *rel.begin() == "..") refuse("leaves its folder through \"..\"");
  if (!strictlyInside(fs::absolute(folder).lexically_normal(), fs::absolute(joined).lexically_normal()) ||
      !strictlyInside(resolved(folder), resolved(joined))) {
    refuse("is not inside its folder (links resolved)");
  }
  return joined.string();
}

}  // namespace aonav

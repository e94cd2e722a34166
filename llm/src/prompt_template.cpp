// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/prompt_template.hpp"

#include "aonav/common/enum_names.hpp"
#include "aonav/common/errors.hpp"

namespace aonav::llm {

namespace {
constexpr EnumName<Protocol> kProtocolNames[] = {{Protocol::kAonav, "aonav"}, {Protocol::kAoPlanner, "ao-planner"}};
}  // namespace

Protocol parseProtocol(const std::string& name) {
  return parseName(kProtocolNames, name, "llm.protocol", "expected aonav or ao-planner");
}

const char* toString(Protocol protocol) { return nameOf(kProtocolNames, protocol); }

std::string renderTemplate(const std::string& text, const std::map<std::string, std::string>& values) {
  std::string out;
  size_t pos = 0;
  while (true) {
    const size_t open = text.find("{{", pos);
    if (open == std::string::npos) {
      out += text.substr(pos);
      return out;
    }
    const size_t close = text.find("}}", open + 2);
    if (close == std::string::npos) throw InvalidArgument("prompt template: unterminated {{ at offset " + std::to_string(open));
    out += text.substr(pos, open - pos);
    const std::string name = text.substr(open + 2, close - open - 2);
    const auto it = values.find(name);
    if (it == values.end()) throw InvalidArgument("prompt template: no value for {{" + name + "}}");
    out += it->second;
    pos = close + 2;
  }
}

}  // namespace aonav::llm

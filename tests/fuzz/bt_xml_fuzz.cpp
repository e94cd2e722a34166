// SPDX-License-Identifier: Apache-2.0
// libFuzzer target for behaviour-tree XML (what `executive.tree` names): registerTreesFromText
// and createTree of every registered tree, with the built-in and the navigation nodes registered.
// Any bytes must give trees or a TreeError / InvalidArgument, never another exception, a crash, a
// hang or a sanitizer report. Trees are built, not ticked (the navigation nodes need an episode).
#include <cstddef>
#include <cstdint>
#include <string>

#include "aonav/common/errors.hpp"
#include "aonav/bt/bt_factory.hpp"
#include "aonav/executive/navigation.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string xml(reinterpret_cast<const char*>(data), size);
  namespace bt = aonav::bt;
  bt::BehaviorTreeFactory factory;
  aonav::executive::registerNavigationNodes(factory);
  try {
    factory.registerTreesFromText(xml, "fuzz.xml");
  } catch (const aonav::InvalidArgument&) {
    return 0;
  }
  for (const std::string& id : factory.registeredTrees()) {
    try {
      const bt::Tree tree = factory.createTree(id);
      if (tree.nodes().empty()) __builtin_trap();
    } catch (const aonav::InvalidArgument&) {
    }
  }
  try {
    factory.createTree(factory.mainTree());
  } catch (const aonav::InvalidArgument&) {
  }
  return 0;
}

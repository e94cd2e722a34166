// SPDX-License-Identifier: Apache-2.0
// libFuzzer target for behaviour-tree XML (what `executive.tree` names): registerTreesFromText
// and createTree of every registered tree, with the built-in and the navigation nodes registered;
// then the nav2 dialect's reading (v3 documents accepted) and checkTrees.
// Any bytes must give trees or a TreeError / InvalidArgument, never another exception, a crash, a
// hang or a sanitizer report. Trees are built, not ticked (the navigation nodes need an episode).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "aonav/common/errors.hpp"
#include "aonav/bt/bt_factory.hpp"
#include "aonav/bt/nav2_dialect.hpp"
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
  // `aonav tree --validate --dialect nav2`: a BehaviorTree.CPP v3 document is read with the v3 to v4
  // rules, then checked against Nav2's control and decorator models.
  static const std::vector<bt::NodeModel> nav2_models = bt::nav2ControlAndDecoratorModels();
  bt::BehaviorTreeFactory nav2;
  aonav::executive::registerNavigationNodes(nav2);
  try {
    bt::TreeReadOptions read;
    read.accept_v3 = true;
    nav2.registerTreesFromText(xml, "fuzz.xml", read);
    bt::TreeCheckOptions options;
    options.foreign = nav2_models;
    options.dialect_leaves = true;
    nav2.checkTrees(options);
  } catch (const aonav::InvalidArgument&) {
  }
  return 0;
}

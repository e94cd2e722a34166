// SPDX-License-Identifier: Apache-2.0
#pragma once

/// @file
/// BehaviorTree.CPP's FileLogger2 file (`.btlog`), which Groot2 replays: one tree run, its XML
/// with every node's `_uid`, its start time and each status transition.
///
/// The layout, all integers little-endian (as BehaviorTree.CPP's src/loggers/bt_file_logger_v2.cpp
/// writes it, protocol 1):
///  - the 18 bytes "BTCPP4-FileLogger2", then one protocol byte, 1;
///  - an int32 N, then N bytes of the tree's XML (groot2TreeXml);
///  - an int64: the start, in microseconds since the Unix epoch (wall clock);
///  - 9 bytes per transition: the low 6 bytes of the microseconds since the start, the uint16 uid
///    of the node, and one byte of the node's new status in BehaviorTree.CPP's numbering (IDLE 0,
///    RUNNING 1, SUCCESS 2, FAILURE 3; aonav has no SKIPPED, 4). The previous status is not stored:
///    it is the node's status of its last record (IDLE before the first).

#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "aonav/bt/behavior_tree.hpp"
#include "aonav/bt/bt_factory.hpp"

namespace aonav::bt {

/// The first bytes of a FileLogger2 file.
inline constexpr const char* kGroot2LogMagic = "BTCPP4-FileLogger2";
/// The protocol byte after kGroot2LogMagic.
inline constexpr std::uint8_t kGroot2LogProtocol = 1;
/// Bytes of one transition record.
inline constexpr std::size_t kGroot2TransitionBytes = 9;
/// The most nodes a FileLogger2 file can number (uids are 16 bits, the root is 1).
inline constexpr std::size_t kGroot2MaxNodes = std::numeric_limits<std::uint16_t>::max();

/// The status as BehaviorTree.CPP's NodeStatus numbers it: IDLE 0, RUNNING 1, SUCCESS 2, FAILURE 3.
std::uint8_t groot2Status(NodeStatus status);

/// The tree as BehaviorTree.CPP's WriteTreeToXML(tree, add_metadata = true, add_builtin_models =
/// true) writes it: `<root BTCPP_format="4">`, then one `<BehaviorTree ID="..." _fullpath="...">`
/// for the main tree (`_fullpath` empty) and one for each SubTree instance, in the order of
/// Tree::nodes(); every node as `<ID name="..." _uid="N" port="value"...>` (a SubTree as
/// `<SubTree ID="Sub" _fullpath="..." _uid="N"/>`, its nodes in their own `<BehaviorTree>`);
/// then the `<TreeNodesModel>` of every type `factory` declares (writeTreeNodesModel). The uid of
/// a node is 1 + its index in Tree::nodes() (depth first, as BehaviorTree.CPP numbers nodes when
/// it builds a tree). The ports of a SubTree (its remapping) and attributes starting with `_` are
/// not written. `factory` is the one that built `tree` (it names the SubTrees' BehaviorTrees).
/// @throws TreeError when the tree has more than kGroot2MaxNodes nodes.
std::string groot2TreeXml(const Tree& tree, const BehaviorTreeFactory& factory);

namespace internal {
struct Groot2LogFile;
}  // namespace internal

/// Writes one tree run to a FileLogger2 file. Build the tree with observer() and then call start():
///
///     Groot2Log btlog(path, max_bytes);
///     Tree tree = factory.createTree(id, blackboard, btlog.observer(std::move(text_log)));
///     btlog.start(tree, factory);
///
/// Each record is flushed as it is written, so a run that is killed leaves a readable file. At
/// most `max_bytes` are written: the header always, then records while they fit; later
/// transitions are dropped (truncated() says so; the format has no record for it). Not thread-safe:
/// one tree, ticked by one thread. Copies share the file.
class Groot2Log {
 public:
  /// Creates (or empties) `filename`.
  /// @throws TransitionLogError naming the file when it cannot be created.
  explicit Groot2Log(const std::string& filename, std::uint64_t max_bytes = UINT64_MAX);

  /// The observer to build the tree with: it calls `next` (e.g. fileTransitionLog) first, then
  /// records the transition (from start() on; errors go to `next` only).
  TransitionObserver observer(TransitionObserver next = {}) const;

  /// Writes the header: groot2TreeXml(tree, factory) and the wall-clock time of the tree's
  /// creation (its transitions' time 0). Transitions of nodes of `tree` are recorded from now on;
  /// `tree` must outlive them.
  /// @throws TreeError when the tree has more than kGroot2MaxNodes nodes or start() was called
  /// before; TransitionLogError naming the file when it cannot be written.
  void start(const Tree& tree, const BehaviorTreeFactory& factory);

  const std::string& filename() const;
  /// Transitions recorded so far.
  std::uint64_t transitions() const;
  /// Whether a transition was dropped at the limit.
  bool truncated() const;

 private:
  std::shared_ptr<internal::Groot2LogFile> file_;
};

}  // namespace aonav::bt

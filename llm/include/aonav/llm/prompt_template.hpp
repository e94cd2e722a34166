// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <map>
#include <string>

namespace aonav::llm {

/// How the PathAgent's request is laid out (llm.protocol).
/// - kAonav (default): the text, then the views' images; candidates numbered 1..k every decision;
///   no image detail (the provider's default), no labels, the "New Planning" not fed back.
/// - kAoPlanner: AO-Planner's release (llm/prompting/prompt_manager.py, GPT_api.py): each image
///   preceded by a text label "(front) Locations {1, 2} in Image 0:" and sent with OpenAI's
///   "detail": "low"; the previous decision's "New Planning" appended as "Previous Planning: ..."
///   ("Navigation has just started, with no planning yet." at the first decision); the shown
///   numbers continue across the episode's decisions (ProposalStep).
enum class Protocol { kAonav, kAoPlanner };

/// "aonav" or "ao-planner". @throws InvalidArgument naming llm.protocol and the value.
Protocol parseProtocol(const std::string& name);
const char* toString(Protocol protocol);

/// The prompts of the two LLM calls, our own text with `{{placeholder}}`s (single braces are
/// literal, so JSON schemas can be written as they are). Shipped in config/prompts/.
struct PromptSet {
  std::string low_system;   ///< {{max_waypoints}}
  std::string low_user;     ///< {{instruction}}, {{view}}, {{marker_ids}}, {{max_waypoints}}
  std::string high_system;
  std::string high_user;    ///< {{instruction}}, {{decision}}, {{history}}, {{candidates}}
  /// One line of {{candidates}} per candidate: {{id}}, {{view}}, {{distance_m}} (path end, 0.1 m),
  /// {{bearing_deg}} (to the path end, left positive), {{safety}} (the arm's tag: unchecked in the off
  /// arm, free, repaired). A trailing newline is not part of the line. The shipped line leaves out
  /// {{safety}}, so every arm sends the same text; high_level_candidate_tagged.txt shows it.
  std::string high_candidate;
  std::string retry;        ///< {{error}}
  /// The PathAgent request's layout (llm.protocol); not a text, kept here because it travels with
  /// the prompts to the PathAgent.
  Protocol protocol = Protocol::kAonav;
};

/// Replaces every {{name}} by values[name]. @throws InvalidArgument naming a placeholder that has
/// no value, or an unterminated one.
std::string renderTemplate(const std::string& text, const std::map<std::string, std::string>& values);

}  // namespace aonav::llm

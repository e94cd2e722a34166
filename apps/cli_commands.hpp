// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

namespace aonav::apps {

/// Executes one parsed command; returns its exit code.
using Runner = std::function<int()>;

/// Each adds one sub-command with its options to `app` and returns the runner that executes it with the parsed
/// values (valid while `app` lives). main.cpp adds them in this order, the order of `aonav --help`.
Runner addMapCommand(CLI::App& app);
Runner addCheckCommand(CLI::App& app);
Runner addRepairCommand(CLI::App& app);
Runner addActionsCommand(CLI::App& app);
Runner addDemoCommand(CLI::App& app);
Runner addBenchCommand(CLI::App& app);
Runner addRenderCommand(CLI::App& app);
Runner addEpisodesCommand(CLI::App& app);
Runner addMetricsCommand(CLI::App& app);
Runner addProposeCommand(CLI::App& app);
Runner addRunCommand(CLI::App& app);
Runner addCompareCommand(CLI::App& app);
Runner addSafetyCostCommand(CLI::App& app);
Runner addMergeCommand(CLI::App& app);
Runner addRegressCommand(CLI::App& app);
Runner addCorpusCommand(CLI::App& app);
Runner addTreeCommand(CLI::App& app);
Runner addPseudolabelsCommand(CLI::App& app);
Runner addConfigCommand(CLI::App& app);

}  // namespace aonav::apps

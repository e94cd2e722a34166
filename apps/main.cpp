// SPDX-License-Identifier: Apache-2.0
// aonav: the command-line front end. Thin: parses options, calls the libraries, prints JSON.
#include <csignal>
#include <filesystem>
#include <iostream>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <yaml-cpp/exceptions.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/llm/redaction.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "cli_commands.hpp"
#include "propose_command.hpp"

namespace {

// The values of the key variables an error message could hold: OPENAI_API_KEY, GEMINI_API_KEY and
// every variable an api_key_env names on the command line (--set llm.low.api_key_env=NAME).
std::vector<std::string> keysOf(int argc, char** argv) {
  std::vector<std::string> names = {"OPENAI_API_KEY", "GEMINI_API_KEY"};
  const std::string option = "api_key_env=";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const size_t at = arg.find(option);
    if (at != std::string::npos) names.push_back(arg.substr(at + option.size()));
  }
  std::vector<std::string> keys;
  for (const std::string& name : names) {
    if (auto value = aonav::apps::environmentVariable(name)) keys.push_back(std::move(*value));
  }
  return keys;
}

// "aonav <command>: error: <message>" on stderr; exit code 2, as for every refused input. The last
// net for credentials: a message quoting an input or the command line (a base_url with
// user:password@ or ?key=, a key's value) is redacted (the libraries redact where they can).
int reportError(const std::string& command, const std::string& message, int argc, char** argv) {
  std::string shown;
  try {
    shown = aonav::llm::redactCredentials(message, keysOf(argc, argv));
  } catch (const std::exception&) {  // out of memory: nothing unredacted is printed
    shown = "(a message that could not be redacted, not printed)";
  }
  std::cerr << "aonav" << (command.empty() ? "" : " " + command) << ": error: " << shown << "\n";
  return 2;
}

// The command line, shortened, for errors that cannot name their input themselves (out of memory).
std::string commandLine(int argc, char** argv) {
  std::string line = "aonav";
  for (int i = 1; i < argc; ++i) line += std::string(" ") + argv[i];
  return aonav::shortPrefix(line, 200);
}

// Runs `body` and turns every exception into a named error with exit code 2: a hostile input
// never reaches std::terminate (exit 134). The libraries name the file, field and value where
// the input enters; this is the safety net for whatever still escapes them.
template <typename Body>
int reportingErrors(const std::string& command, int argc, char** argv, Body&& body) {
  try {
    return body();
  } catch (const aonav::InvalidArgument& e) {
    return reportError(command, e.what(), argc, argv);
  } catch (const std::filesystem::filesystem_error& e) {
    std::string message = e.code().message();
    if (!e.path1().empty()) message += ": " + e.path1().string();
    if (!e.path2().empty()) message += " -> " + e.path2().string();
    return reportError(command, message + " (" + e.what() + ")", argc, argv);
  } catch (const nlohmann::json::exception& e) {
    return reportError(command, std::string("JSON: ") + e.what() + " (while running " + commandLine(argc, argv) + ")",
                       argc, argv);
  } catch (const YAML::Exception& e) {
    return reportError(command, std::string("YAML: ") + e.what() + " (while running " + commandLine(argc, argv) + ")",
                       argc, argv);
  } catch (const std::bad_alloc& e) {
    return reportError(command, std::string("out of memory (") + e.what() + ") while running " + commandLine(argc, argv),
                       argc, argv);
  } catch (const std::exception& e) {
    // Whatever did not name its input: the command line does.
    return reportError(command, std::string(e.what()) + " (while running " + commandLine(argc, argv) + ")", argc,
                       argv);
  } catch (...) {
    return reportError(command, "unknown exception while running " + commandLine(argc, argv), argc, argv);
  }
}

// Names every sub-command of `app`, comma-separated.
std::string commandNames(CLI::App& app) {
  std::string names;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    names += (names.empty() ? "" : ", ") + sub->get_name();
  }
  return names;
}

bool isCommand(CLI::App& app, const std::string& name) {
  for (CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    if (sub->check_name(name)) return true;
  }
  return false;
}

int runMain(int argc, char** argv) {
  CLI::App app{
      "aonav: a navigation executive that proves LLM-proposed paths safe before the robot "
      "moves (OctoMap + FCL swept checks + OMPL repair + rotate-then-forward control).\n"
      "Run 'aonav demo' for the built-in example."};
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 done (a colliding path is a verdict, not an error); 1 aonav regress found a regression; "
      "2 bad input, a limit exceeded or a file that cannot be written (the message names the file, field and "
      "value); 3 aonav propose ran but every model call of the step failed. A run or compare stopped by llm.budget_usd "
      "exits 0 with \"stopped\": \"budget\" in its JSON (finished rows kept; rerun to continue). Input limits: README.md.");

  // One function per command (cli_commands.cpp), in the order of --help.
  std::vector<std::pair<const CLI::App*, aonav::apps::Runner>> commands;
  for (auto addCommand :
       {aonav::apps::addMapCommand, aonav::apps::addCheckCommand, aonav::apps::addRepairCommand,
        aonav::apps::addActionsCommand, aonav::apps::addDemoCommand, aonav::apps::addBenchCommand,
        aonav::apps::addRenderCommand, aonav::apps::addEpisodesCommand, aonav::apps::addMetricsCommand,
        aonav::apps::addProposeCommand, aonav::apps::addRunCommand, aonav::apps::addCompareCommand,
        aonav::apps::addSafetyCostCommand, aonav::apps::addMergeCommand, aonav::apps::addRegressCommand,
        aonav::apps::addCorpusCommand,
        aonav::apps::addTreeCommand, aonav::apps::addPseudolabelsCommand, aonav::apps::addConfigCommand}) {
    aonav::apps::Runner runner = addCommand(app);
    commands.emplace_back(app.get_subcommands([](const CLI::App*) { return true; }).back(), std::move(runner));
  }

  // An unknown command is named (CLI11 alone says "A subcommand is required").
  if (argc > 1 && argv[1][0] != '-' && !isCommand(app, argv[1])) {
    std::cerr << "aonav: unknown command '" << aonav::shortPrefix(argv[1]) << "' (commands: " << commandNames(app)
              << "; see aonav --help)\n";
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    const std::vector<CLI::App*> given = app.get_subcommands();
    const std::string name = given.empty() ? "" : " " + given.front()->get_name();
    std::cerr << "aonav" << name << ": error: " << aonav::llm::redactCredentials(e.what(), keysOf(argc, argv))
              << "\n(see aonav" << name << " --help)\n";
    return 2;
  }
  const std::vector<CLI::App*> given = app.get_subcommands();
  const std::string command = given.empty() ? "" : given.front()->get_name();

  // Reproducible repairs: the same inputs give the same detours run after run.
  aonav::planning::setPlannerSeed(1);
  return reportingErrors(command, argc, argv, [&]() {
    for (const auto& [cmd, runner] : commands) {
      if (*cmd) return runner();
    }
    return 2;
  });
}

}  // namespace

int main(int argc, char** argv) {
  // A file-size limit (ulimit -f, systemd LimitFSIZE=) makes writes fail with EFBIG, which every
  // writer reports naming the file (exit 2), instead of killing aonav with SIGXFSZ mid-write.
  std::signal(SIGXFSZ, SIG_IGN);
  // Setting up the options can throw too (out of memory): nothing escapes to std::terminate.
  return reportingErrors("", argc, argv, [&]() { return runMain(argc, argv); });
}

// The CLI's shell completion scripts and man page, generated from the CLI11 app that the verb table
// builds (clients/main.cc): the same declarations as --help, never a hand-written copy.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <string_view>

namespace clients {

// The shells `tensegrity completion SHELL` writes a script for.
inline constexpr std::string_view kCompletionShells[] = {"bash", "zsh", "fish"};

// The completion script of `app`'s verbs (subcommands, nested ones included) and their options for
// `shell`, one of kCompletionShells: bash (a `complete -F` function), zsh (the bash function through
// bashcompinit) or fish (`complete -c` lines). `output_formats` are the values offered after -o/--output.
std::string CompletionScript(const CLI::App& app, std::string_view shell, std::string_view output_formats);

// The man page of `app` (roff, man(7)): name, synopsis, the app's own options, each verb with its help,
// options and footer, and the app's footer (the environment and exit codes). `version` heads the page.
std::string ManPage(const CLI::App& app, std::string_view version);

}  // namespace clients

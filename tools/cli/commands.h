// commands.h: each subcommand registers itself on the app and, when chosen,
// sets the action main() runs after parsing.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace ag::cli {

void add_devices_command(CLI::App& app, std::function<int()>& action);
void add_render_command(CLI::App& app, std::function<int()>& action);
void add_dump_command(CLI::App& app, std::function<int()>& action);
void add_bench_command(CLI::App& app, std::function<int()>& action);
void add_view_command(CLI::App& app, std::function<int()>& action);

}  // namespace ag::cli

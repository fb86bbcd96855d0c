// Command-line parsing shared by the programs: a bad option is one line on stderr that names
// the program and the option, and exit status 2, as every other input error (CLI11's own exit
// prints two lines and returns codes of 100 and more). Every program gets --version.
#pragma once

#include <CLI/CLI.hpp>

#include <iostream>
#include <new>
#include <optional>
#include <string>

#include "build_version.hpp"  // generated at build time (cmake/BuildVersion.cmake)

namespace cnnsvo::apps {

// The build's version: `git describe --always --dirty` of the tree it was built from. The JSON
// outputs carry it as "version", so that a figure names the build that measured it.
inline std::string buildVersion() { return CNNSVO_BUILD_VERSION; }

// The last catch of a program: out of memory says so (its what() is a bare "std::bad_alloc").
inline std::string errorMessage(const std::exception& e) {
  if (dynamic_cast<const std::bad_alloc*>(&e))
    return std::string("out of memory (") + e.what() + "): a smaller input or a machine with more memory";
  return e.what();
}

// A program's exit status once its work is done: a standard output that could not all be
// written (a full disk) is a one-line error and status 2, or the program's own failure
// status; `--json > /dev/full` once passed for a complete result. (A closed pipe kills the
// program with SIGPIPE first, unless the signal is ignored.)
inline int stdoutStatus(const std::string& program, int status) {
  std::cout.flush();
  if (std::cout) return status;
  std::cerr << program << ": error: standard output: expected a complete write (is the disk full?)"
            << std::endl;
  return status != 0 ? status : 2;
}

// The first option given an empty value (`--plot ''`), or null. An empty path or name would
// silently mean "not given" (no plot, no config file), which the user did not ask for.
inline const CLI::Option* optionWithAnEmptyValue(const CLI::App& app) {
  for (const CLI::Option* option : app.get_options()) {
    if (option->count() == 0 || option->get_type_size() == 0) continue;  // not given, or a flag
    for (const std::string& value : option->results())
      if (value.empty()) return option;
  }
  return nullptr;
}

// nullopt when the program should go on; otherwise its exit status (0 after --help).
inline std::optional<int> parseCommandLine(CLI::App& app, int argc, char** argv) {
  std::string program = argc > 0 ? std::string(argv[0]) : app.get_name();
  program = program.substr(program.find_last_of('/') + 1);
  app.set_version_flag("--version", program + " " + buildVersion(), "print the build's version (git commit) and exit");
  try {
    app.parse(argc, argv);
    if (const CLI::Option* empty = optionWithAnEmptyValue(app)) {
      std::cerr << program << ": error: " << empty->get_name() << ": expected a value, found an empty one" << std::endl;
      return 2;
    }
    return std::nullopt;
  } catch (const CLI::Success& e) {  // --help, --version: on stdout
    return stdoutStatus(program, app.exit(e));
  } catch (const CLI::ParseError& e) {
    std::cerr << program << ": error: " << e.what() << " (--help lists the options)" << std::endl;
    return 2;
  }
}

}  // namespace cnnsvo::apps

// The command-line front end, as a library function so tests can drive it in-process.
//
//   upm-engine --config FILE [--out DIR] [--threads N] [--set /json/pointer=VALUE]...
//              [--validate-only] [--print-config] [--help] [--version]
//
// Exit codes: 0 success (also --validate-only, --print-config, --help, --version); 2 usage or
// config error, including an output directory that cannot be created or written (checked before
// anything is written); 1 failure during the run; 128 + signal after SIGINT/SIGTERM.
#pragma once

#include <iosfwd>

#include "engine/module.hpp"

namespace upm {

int run_cli(int argc, char** argv, const Registry& registry, std::ostream& out, std::ostream& err);

// Installs SIGINT/SIGTERM handlers (unconditionally, also where SIGINT is inherited as ignored)
// that ask the running simulation to finish its step and stop cleanly.
void install_signal_handlers();

}  // namespace upm

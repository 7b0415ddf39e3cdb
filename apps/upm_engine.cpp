// upm-engine: the command-line front end. All logic lives in engine/cli.cpp.
#include <iostream>

#include "engine/cli.hpp"
#include "modules/registry.hpp"

int main(int argc, char** argv) {
  upm::install_signal_handlers();
  return upm::run_cli(argc, argv, upm::modules::registry(), std::cout, std::cerr);
}

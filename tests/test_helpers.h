// Small helpers shared by the test files.
#pragma once

#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <filesystem>
#include <string>

namespace mvrl_test {

// A fresh empty directory under the system temp dir, unique per call.
inline std::string temp_dir(const std::string& name) {
  static int counter = 0;
  namespace fs = std::filesystem;
  const fs::path p = fs::temp_directory_path() /
                     ("mvrl_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + "_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

// `cmd` run by bash -c (single quotes inside it must be avoided); its exit status, -1 when killed.
inline int shell(const std::string& cmd) {
  const int rc = std::system(("bash -c '" + cmd + "'").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// REQUIRE_THROWS_WITH that the message contains `text`.
#define MVRL_REQUIRE_THROWS_CONTAINING(expr, text) \
  REQUIRE_THROWS_WITH(expr, Catch::Matchers::Contains(text))

}  // namespace mvrl_test

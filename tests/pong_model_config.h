// A Pong model experiment small enough for a test: pong_model_quick.json
// with datasets of 2 episodes of at most 40 steps collected into `dir`, and
// one view pair (original-mirror).
#pragma once

#include <string>

#include "core/config.h"

namespace mvrl_test {

inline mvrl::json tiny_pong_model_config(const std::string& dir) {
  mvrl::json c = mvrl::load_json_file(std::string(MVRL_SOURCE_DIR) + "/experiments/configs/pong_model_quick.json");
  for (const char* part : {"data", "validation_data"}) {
    c[part]["file"] = dir + "/" + part + ".mvds";
    c[part]["collect"]["episodes"] = 2;
    c[part]["collect"]["env"]["num_envs"] = 1;
    c[part]["collect"]["env"]["options"]["max_episode_steps"] = 40;
  }
  c["partners"] = {"mirror"};
  return c;
}

}  // namespace mvrl_test

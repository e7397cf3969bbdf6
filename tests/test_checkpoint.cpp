#include <filesystem>

#include "core/checkpoint.h"
#include "core/resume.h"
#include "core/run_dir.h"
#include "test_helpers.h"

namespace {

struct NetImpl : torch::nn::Module {
  NetImpl(int64_t in, int64_t hidden) {
    fc1 = register_module("fc1", torch::nn::Linear(in, hidden));
    fc2 = register_module("fc2", torch::nn::Linear(hidden, 1));
    register_buffer("count", torch::zeros({1}));
  }
  torch::Tensor forward(torch::Tensor x) { return fc2(torch::tanh(fc1(x))); }
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(Net);

}  // namespace

TEST_CASE("checkpoint: modules, optimizer, counters, RNG round trip", "[checkpoint]") {
  const std::string f = mvrl_test::temp_dir("ckpt") + "/ckpt_10.pt";
  torch::manual_seed(0);
  Net a(3, 8);
  torch::optim::Adam opt_a(a->parameters(), torch::optim::AdamOptions(1e-2));
  for (int i = 0; i < 3; ++i) {
    opt_a.zero_grad();
    a->forward(torch::randn({4, 3})).pow(2).mean().backward();
    opt_a.step();
  }
  {
    mvrl::CheckpointWriter w("test");
    w.add_module("net", *a);
    w.add_optimizer("opt", opt_a);
    w.add_counter("updates", 3);
    w.add_tensor("mean", torch::arange(4.0));
    w.add_json("meta", {{"k", 1}});
    w.add_string("rng", "abc");
    w.add_torch_rng();
    w.save(f);
  }
  const torch::Tensor expected_next = torch::randn({5});

  torch::manual_seed(123);
  Net b(3, 8);
  torch::optim::Adam opt_b(b->parameters(), torch::optim::AdamOptions(1e-2));
  mvrl::CheckpointReader r(f, "test");
  r.load_module("net", *b);
  r.load_optimizer("opt", opt_b);
  REQUIRE(r.counter("updates") == 3);
  REQUIRE(torch::equal(r.tensor("mean"), torch::arange(4.0)));
  REQUIRE(r.json_value("meta")["k"] == 1);
  REQUIRE(r.string("rng") == "abc");
  r.restore_torch_rng();
  REQUIRE(torch::equal(torch::randn({5}), expected_next));
  for (size_t i = 0; i < a->parameters().size(); ++i)
    REQUIRE(torch::equal(a->parameters()[i], b->parameters()[i]));
  // Same optimizer state: one more identical step keeps the two equal.
  const auto x = torch::randn({4, 3});
  opt_a.zero_grad();
  a->forward(x).pow(2).mean().backward();
  opt_a.step();
  opt_b.zero_grad();
  b->forward(x).pow(2).mean().backward();
  opt_b.step();
  for (size_t i = 0; i < a->parameters().size(); ++i)
    REQUIRE(torch::allclose(a->parameters()[i], b->parameters()[i]));
  MVRL_REQUIRE_THROWS_CONTAINING(r.counter("missing"), "no counter \"counter.missing\"");
}

TEST_CASE("checkpoint: wrong architecture, truncated, foreign and missing files give clear errors",
          "[checkpoint]") {
  const std::string dir = mvrl_test::temp_dir("ckpt_bad");
  const std::string f = dir + "/ckpt_1.pt";
  Net a(3, 8);
  {
    mvrl::CheckpointWriter w("test");
    w.add_module("net", *a);
    w.save(f);
  }
  Net wider(3, 16);
  mvrl::CheckpointReader r(f);
  MVRL_REQUIRE_THROWS_CONTAINING(r.load_module("net", *wider), "different architecture");
  MVRL_REQUIRE_THROWS_CONTAINING(r.load_module("net", *wider), "checkpoint has fc1.weight [8,3], this model has fc1.weight [16,3]");
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::CheckpointReader(f, "ppo"), "written by \"test\", expected \"ppo\"");

  // Truncated: keep the first half of the bytes.
  const auto size = std::filesystem::file_size(f);
  std::filesystem::copy_file(f, dir + "/trunc.pt");
  std::filesystem::resize_file(dir + "/trunc.pt", size / 2);
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::CheckpointReader(dir + "/trunc.pt"), "not a readable checkpoint");

  std::ofstream(dir + "/foreign.pt") << "this is not a checkpoint";
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::CheckpointReader(dir + "/foreign.pt"), "not a readable checkpoint");

  // A valid torch archive without mvrl's marker.
  torch::serialize::OutputArchive other;
  other.write("x", torch::ones({2}));
  other.save_to(dir + "/other.pt");
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::CheckpointReader(dir + "/other.pt"), "not an mvrl checkpoint");

  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::CheckpointReader(dir + "/nope.pt"), "no such checkpoint");
  REQUIRE(mvrl::latest_checkpoint(dir) == f);
  // No temporary files left behind by the atomic save.
  for (const auto& e : std::filesystem::directory_iterator(dir))
    REQUIRE(e.path().string().find(".tmp.") == std::string::npos);
}

TEST_CASE("checkpoint: a bit flip anywhere or a cut-off end is refused by the checksum", "[checkpoint]") {
  const std::string dir = mvrl_test::temp_dir("ckpt_sum");
  const std::string f = dir + "/ckpt_1.pt";
  Net a(3, 8);
  {
    mvrl::CheckpointWriter w("test");
    w.add_module("net", *a);
    w.add_counter("n", 7);
    w.save(f);
  }
  std::string bytes;
  {
    std::ifstream in(f, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  REQUIRE(mvrl::CheckpointReader(f, "test").counter("n") == 7);
  const std::string g = dir + "/ckpt_2.pt";
  // Flips in the tensor data (which LibTorch's reader would load silently), the zip index, the trailer.
  for (const size_t at : {bytes.size() / 3, bytes.size() / 2, bytes.size() - 40, bytes.size() - 10}) {
    CAPTURE(at);
    std::string bad = bytes;
    bad[at] = static_cast<char>(bad[at] ^ 0x10);
    std::ofstream(g, std::ios::binary) << bad;
    REQUIRE_THROWS_AS(mvrl::CheckpointReader(g, "test"), mvrl::CheckpointError);
  }
  std::ofstream(g, std::ios::binary) << bytes.substr(0, bytes.size() - 5);
  REQUIRE_THROWS_AS(mvrl::CheckpointReader(g, "test"), mvrl::CheckpointError);
}

TEST_CASE("checkpoint: rotation and the newest checkpoint ignore names the run did not write", "[checkpoint]") {
  const std::string dir = mvrl_test::temp_dir("ckpt_names");
  for (const char* name : {"ckpt_5.pt", "ckpt_40.pt", "ckpt_300.pt", "ckpt_best.pt", "ckpt_.pt", "ckpt_1e3.pt",
                           "ckpt_99999999999999999999.pt", "ckpt_7.pt.tmp.123", "notes.txt"})
    std::ofstream(dir + "/" + name) << "x";
  REQUIRE(mvrl::latest_checkpoint(dir) == dir + "/ckpt_300.pt");
  REQUIRE(mvrl::list_checkpoints(dir).size() == 3);
  mvrl::keep_last_checkpoints(dir, 1);
  REQUIRE_FALSE(std::filesystem::exists(dir + "/ckpt_5.pt"));
  REQUIRE_FALSE(std::filesystem::exists(dir + "/ckpt_40.pt"));
  REQUIRE(std::filesystem::exists(dir + "/ckpt_300.pt"));
  REQUIRE(std::filesystem::exists(dir + "/ckpt_best.pt"));
  // Leftovers of killed atomic writes go; everything else stays.
  mvrl::remove_stale_temp_files(dir);
  REQUIRE_FALSE(std::filesystem::exists(dir + "/ckpt_7.pt.tmp.123"));
  REQUIRE(std::filesystem::exists(dir + "/notes.txt"));
}

TEST_CASE("checkpoint: resuming falls back to an older checkpoint when the newest cannot be read", "[checkpoint]") {
  const std::string dir = mvrl_test::temp_dir("ckpt_fallback");
  for (int n : {10, 20}) {
    mvrl::CheckpointWriter w("test");
    w.add_counter("n", n);
    w.save(dir + "/ckpt_" + std::to_string(n) + ".pt");
  }
  std::ofstream(dir + "/ckpt_30.pt") << "garbage";
  std::vector<int> attempts;
  int64_t n = -1;
  const std::string used = mvrl::resume_from_newest(dir, [&](const std::string& file, int attempt) {
    attempts.push_back(attempt);
    n = mvrl::CheckpointReader(file, "test").counter("n");
  });
  REQUIRE(used == dir + "/ckpt_20.pt");
  REQUIRE(n == 20);
  REQUIRE(attempts == std::vector<int>{0, 1});
  std::ofstream(dir + "/ckpt_10.pt") << "garbage";
  std::ofstream(dir + "/ckpt_20.pt") << "garbage";
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::resume_from_newest(dir, [](const std::string& f, int) { mvrl::CheckpointReader r(f); }),
                                 "no checkpoint can be read");
  REQUIRE(mvrl::resume_from_newest(mvrl_test::temp_dir("ckpt_none"), [](const std::string&, int) {}) == "");
}

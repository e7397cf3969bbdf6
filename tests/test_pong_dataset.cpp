#include <filesystem>
#include <fstream>

#include "envs/pong/collect.h"
#include "envs/pong/dataset.h"
#include "envs/pong/sequence_loader.h"
#include "envs/views/pong_views.h"
#include "test_helpers.h"

using namespace mvrl;
using namespace mvrl::pong;

namespace {

// Episode e has `len` frames of 2x2; every pixel of frame t holds e*50 + t,
// action t is t % 6 and reward t is (t % 3) - 1, so any sample can be checked.
Episode synthetic_episode(int e, int len) {
  Episode ep;
  for (int t = 0; t < len; ++t) {
    for (int k = 0; k < 4; ++k) ep.frames.push_back(static_cast<uint8_t>(e * 50 + t));
    if (t + 1 < len) {
      ep.actions.push_back(static_cast<uint8_t>(t % 6));
      ep.rewards.push_back(static_cast<int8_t>(t % 3 - 1));
    }
  }
  ep.truncated = e % 2 == 0;
  ep.terminated = !ep.truncated;
  return ep;
}

std::string write_synthetic(const std::string& dir, const std::vector<int>& lengths, bool close = true) {
  const std::string file = dir + "/data.mvds";
  DatasetWriter w(file, 2, 2, 6);
  for (size_t e = 0; e < lengths.size(); ++e) w.write(synthetic_episode(static_cast<int>(e), lengths[e]));
  if (close) w.close();
  return file;
}

void truncate_file(const std::string& file, std::uintmax_t size) { std::filesystem::resize_file(file, size); }

}  // namespace

TEST_CASE("pong dataset: written episodes read back exactly", "[pong][dataset]") {
  const std::string file = write_synthetic(mvrl_test::temp_dir("ds"), {5, 3, 8});
  DatasetReader r(file);
  REQUIRE(r.complete());
  REQUIRE(r.num_episodes() == 3);
  REQUIRE(r.num_frames() == 16);
  REQUIRE(r.height() == 2);
  REQUIRE(r.num_actions() == 6);
  for (int e = 0; e < 3; ++e) {
    const Episode want = synthetic_episode(e, std::vector<int>{5, 3, 8}[static_cast<size_t>(e)]);
    const EpisodeView& got = r.episode(e);
    REQUIRE(got.number == static_cast<uint64_t>(e));
    REQUIRE(got.terminated == want.terminated);
    REQUIRE(got.truncated == want.truncated);
    REQUIRE(std::vector<uint8_t>(got.frames, got.frames + want.frames.size()) == want.frames);
    REQUIRE(std::vector<uint8_t>(got.actions, got.actions + want.actions.size()) == want.actions);
    REQUIRE(std::vector<int8_t>(got.rewards, got.rewards + want.rewards.size()) == want.rewards);
  }
  REQUIRE(quantize(0.0f) == 0);
  REQUIRE(quantize(1.0f) == 255);
  REQUIRE(dequantize(quantize(0.4f)) == Approx(0.4f).margin(1.0 / 510));
}

TEST_CASE("pong dataset: a killed writer's file reads up to its last complete episode", "[pong][dataset]") {
  const std::string dir = mvrl_test::temp_dir("ds_kill");
  const std::string file = write_synthetic(dir, {5, 3, 8}, false);  // no end marker, as after a kill
  const auto full = std::filesystem::file_size(file);
  {
    DatasetReader r(file);
    REQUIRE_FALSE(r.complete());
    REQUIRE(r.num_episodes() == 3);
  }
  truncate_file(file, full - 7);  // inside the last episode
  DatasetReader r(file);
  REQUIRE(r.num_episodes() == 2);
  REQUIRE(r.ignored_tail_bytes() > 0);
  DatasetReader::Options strict;
  strict.allow_partial_tail = false;
  MVRL_REQUIRE_THROWS_CONTAINING(DatasetReader(file, strict), "truncated: episode 2");
}

TEST_CASE("pong dataset: truncated, foreign and corrupt files give clear errors", "[pong][dataset]") {
  const std::string dir = mvrl_test::temp_dir("ds_bad");
  const std::string file = write_synthetic(dir, {5});
  truncate_file(file, 20);
  MVRL_REQUIRE_THROWS_CONTAINING(DatasetReader{file}, "truncated: 20 bytes, shorter than the 32-byte header");
  {
    std::ofstream(dir + "/foreign.mvds") << "PK\x03\x04 this is a zip file, not a dataset, honestly";
  }
  MVRL_REQUIRE_THROWS_CONTAINING(DatasetReader{dir + "/foreign.mvds"}, "not an mvrl Pong dataset");
  MVRL_REQUIRE_THROWS_CONTAINING(DatasetReader{dir + "/missing.mvds"}, "cannot open");

  const std::string good = write_synthetic(mvrl_test::temp_dir("ds_flip"), {5});
  {
    std::fstream f(good, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(32 + 32 + 3);  // a frame byte of episode 0
    f.put('\x7f');
  }
  MVRL_REQUIRE_THROWS_CONTAINING(DatasetReader{good}, "fails its checksum");
}

TEST_CASE("pong dataset: sequences never cross an episode boundary", "[pong][dataset]") {
  auto data = std::make_shared<DatasetReader>(write_synthetic(mvrl_test::temp_dir("ds_seq"), {5, 3, 8, 2}));
  SequenceLoader loader(data, {"original", "mirror"});
  REQUIRE(loader.num_windows(3) == 2 + 0 + 5 + 0);  // windows of 4 frames
  Rng rng(5);
  std::set<std::pair<int64_t, int64_t>> seen;
  for (int it = 0; it < 50; ++it) {
    SequenceBatch b = loader.sample(6, 3, rng);
    REQUIRE(b.frames.size() == 2);
    REQUIRE(b.frames[0].sizes() == torch::IntArrayRef({6, 4, 1, 2, 2}));
    REQUIRE(b.actions[0].sizes() == torch::IntArrayRef({6, 3}));
    for (int i = 0; i < 6; ++i) {
      const int64_t e = b.episode[0][i].item<int64_t>(), s = b.start[0][i].item<int64_t>();
      seen.insert({e, s});
      REQUIRE((e == 0 || e == 2));  // the only episodes with 4 frames
      for (int t = 0; t < 4; ++t) {
        // Frame values encode (episode, time): consecutive frames of one episode.
        REQUIRE(b.frames[0][i][t][0][0][0].item<float>() == dequantize(static_cast<uint8_t>(e * 50 + s + t)));
        if (t < 3) {
          REQUIRE(b.actions[0][i][t].item<int64_t>() == (s + t) % 6);
          REQUIRE(b.rewards[0][i][t].item<float>() == static_cast<float>((s + t) % 3 - 1));
        }
      }
    }
  }
  REQUIRE(seen.size() == 7);  // every window gets drawn
  MVRL_REQUIRE_THROWS_CONTAINING(loader.sample(2, 8, rng), "has 9 frames");

  // Seeded: the same seed, the same batch.
  Rng a(9), b(9);
  REQUIRE(torch::equal(loader.sample(4, 2, a).frames[1], loader.sample(4, 2, b).frames[1]));
}

TEST_CASE("pong dataset: a collected dataset, corresponding and non-corresponding views", "[pong][dataset]") {
  json cfg = {{"name", "test"},
              {"seed", 3},
              {"episodes", 5},
              {"env",
               {{"name", "pong"},
                {"options", {{"obs", "preprocessed"}, {"max_episode_steps", 40}}},
                {"views", {{{"name", "original"}, {"type", "pong_preprocess"}}}},
                {"num_envs", 3}}}};
  ConfigReader r(cfg);
  const CollectConfig x = read_collect_config(r);
  const std::string file = mvrl_test::temp_dir("ds_collect") + "/pong.mvds";
  const CollectResult res = collect_dataset(x, file, false);
  REQUIRE(res.episodes == 5);
  auto data = std::make_shared<DatasetReader>(file);
  REQUIRE(data->complete());
  REQUIRE(data->num_episodes() == 5);
  REQUIRE(data->height() == 64);
  for (int64_t e = 0; e < 5; ++e) {
    REQUIRE(data->episode(e).num_frames == 41);  // truncated at 40 steps: 41 frames
    REQUIRE(data->episode(e).truncated);
  }

  // The stored frames are the env's Γo: replay env 0's first episode.
  {
    auto env = make_multi_view_env(x.env);
    MultiViewObs o = env->reset(derive_seed(3, 0));
    const EpisodeView& e0 = data->episode(0);
    for (int64_t t = 0; t < 40; ++t) {
      for (int64_t k = 0; k < 4096; ++k) REQUIRE(e0.frames[t * 4096 + k] == quantize(o.views[0][static_cast<size_t>(k)]));
      o = env->step({static_cast<float>(e0.actions[t])}).obs;
    }
  }

  const std::vector<std::string> views = pong::paper_view_names();
  SequenceLoader corresponding(data, views, true);
  Rng rng(1);
  SequenceBatch b = corresponding.sample(4, 25, rng);
  for (size_t v = 0; v < views.size(); ++v) {
    REQUIRE(b.frames[v].sizes() == torch::IntArrayRef({4, 26, 1, 64, 64}));
    REQUIRE(torch::equal(b.actions[v], b.actions[0]));
    REQUIRE(torch::equal(b.start[v], b.start[0]));
    // View v is exactly its transform of view 0's frames.
    torch::Tensor o = b.frames[0].contiguous();
    torch::Tensor expected = torch::empty_like(b.frames[v]);
    for (int64_t k = 0; k < 4 * 26; ++k)
      transform_image(paper_view_transform(views[v]), o.data_ptr<float>() + k * 4096,
                      expected.data_ptr<float>() + k * 4096, 1, 64, 64);
    REQUIRE(torch::equal(b.frames[v], expected));
  }
  REQUIRE(torch::equal(b.frames[3], 1 - b.frames[0]));
  REQUIRE(torch::equal(b.frames[1], b.frames[0].transpose(3, 4)));
  REQUIRE(torch::equal(b.frames[4], b.frames[0].flip(4)));

  SequenceLoader independent(data, {"original", "transposed"}, false);
  bool differ = false;
  for (int it = 0; it < 5 && !differ; ++it) {
    SequenceBatch n = independent.sample(4, 10, rng);
    differ = !torch::equal(n.episode[0], n.episode[1]) || !torch::equal(n.start[0], n.start[1]);
  }
  REQUIRE(differ);
}

// fb-eval's library without processes: the oracle, the profiles' scenarios (what the issue says
// each holds, and that fb-sim reads every one), and the report's per-category rows.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <unistd.h>

#include "eval.hpp"
#include "fb/nao/io.hpp"
#include "scenario.hpp"

using namespace fb::eval;

TEST(EvalOracle, AStillBallIsTheTurnThenTheWalkAtTopSpeed) {
  RunSetup s{.dist0 = 3, .bearing0 = -1.2};
  EXPECT_NEAR(oracle_s(s), 3 / 0.15 + 1.2 / 0.8, 1e-9);
  RunSetup toward = s, away = s;
  double ux = std::cos(s.bearing0), uy = std::sin(s.bearing0);
  toward.vx = -0.5 * ux, toward.vy = -0.5 * uy;
  away.vx = 0.5 * ux, away.vy = 0.5 * uy;
  EXPECT_LT(oracle_s(toward), oracle_s(s) - 1) << "a ball rolling closer is met sooner";
  EXPECT_GT(oracle_s(away), oracle_s(s) + 1) << "and one rolling away later";
  EXPECT_LT(oracle_s(away), 60) << "it stops rolling (fb-sim's rolling resistance)";
}

class Profiles : public ::testing::Test {
protected:
  void SetUp() override {
    char t[] = "/tmp/eval_test_XXXXXX";
    dir_ = mkdtemp(t);
  }
  void TearDown() override {
    for (auto &r : runs_)
      unlink(r.scenario.c_str());
    rmdir(dir_.c_str());
  }
  std::string dir_;
  std::vector<fb::eval::Run> runs_;
};

TEST_F(Profiles, HardCoversWhatTheIssueAsksAndFbSimReadsEveryScenario) {
  runs_ = random_runs(Profile::hard, 200, 5, dir_);
  ASSERT_EQ(runs_.size(), 200u);
  int rolling = 0, near = 0, far = 0, edge = 0, dark = 0, noisy = 0;
  std::set<std::string> cams, fields;
  double fastest = 0;
  for (auto &r : runs_) {
    auto loaded = fb::sim::load_scenario(r.scenario); // as fb-sim reads it
    ASSERT_TRUE(loaded) << loaded.message();
    const auto &sc = *loaded;
    const auto &w = sc.world;
    double hx = sc.field == "spl" ? 4.5 : 3.0;
    double hy = sc.field == "spl" ? 3.0 : 2.0;
    EXPECT_LE(std::abs(w.ball[0]), hx + 1e-9) << r.scenario;
    EXPECT_LE(std::abs(w.ball[1]), hy + 1e-9) << r.scenario;
    EXPECT_LE(std::abs(w.robot.x), hx + 0.5 + 1e-9);
    EXPECT_LE(std::abs(w.robot.y), hy + 0.5 + 1e-9);
    edge += std::abs(w.ball[0]) > hx - 1e-6 || std::abs(w.ball[1]) > hy - 1e-6;
    double d = std::hypot(w.ball[0] - w.robot.x, w.ball[1] - w.robot.y);
    EXPECT_NEAR(d, r.setup.dist0, 1e-4);
    EXPECT_GE(d, 0.1 - 1e-6);
    EXPECT_LE(d, 8 + 1e-6);
    near += d<0.5, far += d> 5;
    double v = std::hypot(w.ball_velocity[0], w.ball_velocity[1]);
    rolling += v > 0;
    fastest = std::max(fastest, v);
    EXPECT_NEAR(v, std::hypot(r.setup.vx, r.setup.vy), 1e-4);
    cams.insert(sc.camera), fields.insert(sc.field);
    EXPECT_EQ(sc.camera, r.setup.camera);
    EXPECT_LE(sc.noise, 25);
    EXPECT_LE(sc.blur, 5);
    EXPECT_GE(sc.lighting, 0.15);
    EXPECT_LE(sc.lighting, 1.6);
    dark += sc.lighting<0.4, noisy += sc.noise> 15;
    EXPECT_NEAR(sc.lighting, r.setup.lighting, 1e-5); // as written: 6 digits
    EXPECT_GE(w.head_yaw, fb::nao::kHeadYawMin);
    EXPECT_LE(w.head_yaw, fb::nao::kHeadYawMax);
    EXPECT_GE(w.head_pitch, fb::nao::kHeadPitchMin);
    EXPECT_LE(w.head_pitch, fb::nao::kHeadPitchMax);
    EXPECT_GT(r.oracle, 0);
  }
  EXPECT_GT(rolling, 40) << "about 30% rolling";
  EXPECT_LT(rolling, 80);
  EXPECT_GT(fastest, 1.2) << "kicked up to 1.5 m/s";
  EXPECT_LE(fastest, 1.5 + 1e-9);
  EXPECT_GT(near, 5) << "balls at the feet";
  EXPECT_GT(far, 10) << "and far away";
  EXPECT_GT(edge, 20) << "on the lines and in the corners";
  EXPECT_GT(dark, 20) << "a dark hall (lighting 0.15-0.4: about 17%)";
  EXPECT_GT(noisy, 50) << "noise above 15 (about 40%)";
  EXPECT_EQ(cams.size(), 2u);
  EXPECT_EQ(fields.size(), 2u);
  auto again = random_runs(Profile::hard, 3, 5, dir_);
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(again[std::size_t(i)].setup.dist0, runs_[std::size_t(i)].setup.dist0)
        << "one seed, one set of scenarios";
}

// A scenario file's own duration is its run's limit, its ball's friction the oracle's.
TEST_F(Profiles, AFileRunKeepsItsDurationAndBallFriction) {
  std::string f = dir_ + "/own.scen.toml";
  runs_.push_back({.name = "own", .scenario = f});
  std::ofstream(f) << "duration = 7\nball = { x = 2, y = 0, vx = 1, vy = 0, friction = 2 }\n";
  auto r = file_run(f);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->limit_s, 7);
  EXPECT_EQ(r->setup.ball_decel, 2);
  RunSetup slippery = r->setup;
  slippery.ball_decel = 0.4;
  EXPECT_LT(oracle_s(r->setup), oracle_s(slippery)) << "a ball that stops sooner is met sooner";
}

TEST_F(Profiles, PaperIsTheTunedDistribution) {
  runs_ = random_runs(Profile::paper, 50, 1, dir_);
  for (auto &r : runs_) {
    auto loaded = fb::sim::load_scenario(r.scenario);
    ASSERT_TRUE(loaded) << loaded.message();
    const auto &sc = *loaded;
    EXPECT_EQ(sc.camera, "v3");
    EXPECT_EQ(sc.field, "spl");
    EXPECT_GE(r.setup.dist0, 0.5);
    EXPECT_LE(r.setup.dist0, 5);
    EXPECT_LE(std::hypot(r.setup.vx, r.setup.vy), 0.4 + 1e-9);
  }
}

TEST(EvalReport, CategoriesCountTheirRuns) {
  std::vector<fb::eval::Run> runs(4);
  runs[0].setup = {.dist0 = 0.3, .bearing0 = 0.1}, runs[0].success = true, runs[0].time = 3;
  runs[1].setup = {
      .dist0 = 3, .bearing0 = 3.0, .vx = 0.5, .noise = 20, .lighting = 0.2, .camera = "v4"};
  runs[2].setup = {.dist0 = 6, .bearing0 = -1.0, .field = "2009"}, runs[2].success = true;
  runs[3].setup = {.dist0 = 1, .bearing0 = 1.0};
  for (auto &r : runs)
    r.name = "r", r.oracle = 2, r.time = r.time ? r.time : 4;
  auto j = nlohmann::json::parse(results_json(runs, 7, Profile::hard, false));
  EXPECT_EQ(j["profile"], "hard");
  EXPECT_EQ(j["successes"], 2);
  std::map<std::string, std::pair<int, int>> got; // "by=value" -> runs, successes
  for (auto &c : j["categories"])
    got[c["by"].get<std::string>() + "=" + c["value"].get<std::string>()] = {c["runs"],
                                                                             c["successes"]};
  using P = std::pair<int, int>;
  EXPECT_EQ(got["distance=0-0.5 m"], P(1, 1));
  EXPECT_EQ(got["distance=0.5-2 m"], P(1, 0));
  EXPECT_EQ(got["distance=2-5 m"], P(1, 0));
  EXPECT_EQ(got["distance=5+ m"], P(1, 1));
  EXPECT_EQ(got["bearing=front"], P(1, 1));
  EXPECT_EQ(got["bearing=behind"], P(1, 0));
  EXPECT_EQ(got["bearing=left"], P(1, 0));
  EXPECT_EQ(got["bearing=right"], P(1, 1));
  EXPECT_EQ(got["ball=rolling"], P(1, 0));
  EXPECT_EQ(got["camera=v4"], P(1, 0));
  EXPECT_EQ(got["field=2009"], P(1, 1));
  EXPECT_EQ(got["light=dark"], P(1, 0));
  EXPECT_EQ(got["light=lit"], P(3, 2));
  EXPECT_EQ(got["noise=noisy"], P(1, 0));
  EXPECT_EQ(got["noise=none"], P(3, 2));
  EXPECT_EQ(got.size(), 18u) << j["categories"].dump();
  EXPECT_EQ(j["per_run"][1]["lighting"], 0.2);
  EXPECT_EQ(j["per_run"][1]["noise_sigma"], 20);
}

// The articulated Nao's counts: a run that fell is counted in falls (and is no success), the
// steps summed, and each run says why it missed.
TEST(EvalReport, FallsStepsAndWhyARunMissed) {
  std::vector<fb::eval::Run> runs(2);
  runs[0].name = "a", runs[0].success = true, runs[0].steps = 40, runs[0].time = 3;
  runs[1].name = "b", runs[1].fell = true, runs[1].steps = 12, runs[1].miss = "fell";
  auto j = nlohmann::json::parse(results_json(runs, 1, Profile::paper, false));
  EXPECT_EQ(j["falls"], 1);
  EXPECT_EQ(j["steps"], 52);
  EXPECT_EQ(j["successes"], 1);
  EXPECT_EQ(j["per_run"][0]["miss"], "");
  EXPECT_EQ(j["per_run"][1]["miss"], "fell");
  EXPECT_EQ(j["per_run"][1]["fell"], true);
  EXPECT_EQ(j["per_run"][1]["steps"], 12);
  EXPECT_NE(fb::eval::progress_line(runs[1], 1, 2).find("(fell)"), std::string::npos);
}

// fb-stub-component: a configurable component for the runtime's tests.
//   fb-stub-component --name X [--actuators a,b] [--children A,B] [--hz 10] [--order 0]
//     [--extra-input NAME] [--extra-param NAME] [--extra-output NAME] [--refuse MSG]
//     [--throw-at-step N]
//     [--oversize-writes]
// Counts its steps, activations and deactivations in X/out/*; activates its children on its first
// step after each activation; on deactivation writes X/out/stopped = true (like Turn stopping the
// walk). For the runtime's error paths: a typed member referring to what the contract lacks
// (--extra-input, --extra-param), one declaring a name at run time (--extra-output), an
// on_activate() that refuses, a step() that throws, writes that fail.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <stdexcept>

#include "fb/component.hpp"
#include "fb/logging.hpp"

using namespace fb;

class TestComponent : public Component {
public:
  std::vector<std::string> children;
  bool spawned = false;
  std::string refuse;
  int throw_at = 0;
  bool oversize = false, thrown = false; // --throw-at-step throws once
  std::unique_ptr<Input<double>> extra_in;
  std::unique_ptr<Param<double>> extra_param;
  std::unique_ptr<Output<double>> extra_out;
  Status on_activate() override {
    spawned = false;
    bump("X/out/activations");
    (void)bb().write(port(n("out/stopped")).value(), false);
    if (!refuse.empty())
      return {Errc::refused, refuse};
    return {};
  }
  void step() override {
    bump("X/out/steps");
    log::debug("step {}", steps() + 1); // seen at FB_LOG_LEVEL=debug only
    if (throw_at && steps() + 1 == std::uint64_t(throw_at) && !thrown && (thrown = true))
      throw std::runtime_error("stub: step " + std::to_string(throw_at) + " fails");
    if (oversize) // over kMaxStringLen: refused by the blackboard, counted by the runtime
      note_.write(std::string(300, 'x'));
    if (!spawned) {
      spawned = true;
      for (auto &c : children) {
        auto st = activate(c);
        (void)bb().set(name() + "/out/last_error", st.ok() ? std::string("") : st.message());
      }
    }
    (void)bb().write(port(n("out/gain_seen")).value(), param("gain").value());
  }
  void on_deactivate() override {
    bump("X/out/deactivations");
    (void)bb().write(port(n("out/stopped")).value(), true);
  }

private:
  Output<std::string> note_{this, "./out/note"};
  std::string n(const std::string &suffix) const { return name() + "/" + suffix; }
  void bump(const std::string &tmpl) {
    std::string v = name() + tmpl.substr(1);
    auto h = port(v).value();               // its own contract names v: an error here is a bug
    auto r = bb().read_as<std::int64_t>(h); // fails once fbd is gone: the runtime then exits 4
    (void)bb().write(h, r.value_or({}).value + 1);
  }
};

int main(int argc, char **argv) {
  CLI::App app{"fb-stub-component"};
  RunOptions o;
  std::vector<std::string> acts, kids;
  double hz = 10;
  int order = 0;
  app.add_option("-b,--blackboard", o.blackboard);
  app.add_option("--name", o.name)->required();
  app.add_option("--actuators", acts)->delimiter(',');
  app.add_option("--children", kids)->delimiter(',');
  app.add_option("--hz", hz);
  app.add_option("--order", order);
  app.add_flag("--reattach", o.reattach);
  bool print = false;
  app.add_flag("--contract", print);
  app.add_option("--heartbeat-ms", o.heartbeat_ms);
  std::string extra_input, extra_param, extra_output, refuse;
  int throw_at = 0;
  bool oversize = false;
  app.add_option("--extra-input", extra_input);
  app.add_option("--extra-param", extra_param);
  app.add_option("--extra-output", extra_output);
  app.add_option("--refuse", refuse);
  app.add_option("--throw-at-step", throw_at);
  app.add_flag("--oversize-writes", oversize);
  CLI11_PARSE(app, argc, argv);
  Contract c{.name = o.name,
             .doc = "test component",
             .freq_hz = hz,
             .order = order,
             .actuators = {acts.begin(), acts.end()},
             .inputs = {},
             .outputs = {{"./out/steps", Type::int64, "steps taken"},
                         {"./out/activations", Type::int64, "times activated"},
                         {"./out/deactivations", Type::int64, "times deactivated"},
                         {"./out/stopped", Type::boolean, "on_deactivate ran last"},
                         {"./out/gain_seen", Type::float64, "gain parameter as step() saw it"},
                         {"./out/note", Type::string, "--oversize-writes"}},
             .params = {{"gain", Type::float64, 1.0, 0.0, 10.0, "a gain"},
                        {"mode", Type::int64, 0, 0, 3, "a mode"},
                        {"enabled", Type::boolean, 1, 0, 1, "a switch"}},
             .children = kids};
  if (print) {
    std::printf("%s\n", contract_json(c).c_str());
    return 0;
  }
  auto comp = std::make_unique<TestComponent>();
  comp->children = kids;
  comp->refuse = refuse;
  comp->throw_at = throw_at;
  comp->oversize = oversize;
  if (!extra_input.empty())
    comp->extra_in = std::make_unique<Input<double>>(comp.get(), RuntimeName{extra_input});
  if (!extra_param.empty())
    comp->extra_param = std::make_unique<Param<double>>(comp.get(), RuntimeName{extra_param});
  if (!extra_output.empty())
    comp->extra_out = std::make_unique<Output<double>>(comp.get(), RuntimeName{extra_output},
                                                       "declared at run time");
  return run_component(o, std::move(c), std::move(comp));
}

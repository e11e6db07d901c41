// fb-stub-component: a configurable component for the runtime's tests.
//   fb-stub-component --name X [--actuators a,b] [--children A,B] [--hz 10] [--order 0]
// Counts its steps, activations and deactivations in X/out/*; activates its children on its first
// step after each activation; on deactivation writes X/out/stopped = true (like Turn stopping the
// walk).
#include <CLI/CLI.hpp>

#include <cstdio>

#include "fb/component.hpp"

using namespace fb;

class TestComponent : public Component {
public:
  std::vector<std::string> children;
  bool spawned = false;
  void on_activate() override {
    spawned = false;
    bump("X/out/activations");
    (void)bb().write(port(n("out/stopped")), false);
  }
  void step() override {
    bump("X/out/steps");
    if (!spawned) {
      spawned = true;
      for (auto &c : children) {
        auto st = activate(c);
        (void)bb().set(name() + "/out/last_error", st.ok() ? std::string("") : st.message());
      }
    }
    (void)bb().write(port(n("out/gain_seen")), param("gain"));
  }
  void on_deactivate() override {
    bump("X/out/deactivations");
    (void)bb().write(port(n("out/stopped")), true);
  }

private:
  std::string n(const std::string &suffix) const { return name() + "/" + suffix; }
  void bump(const std::string &tmpl) {
    std::string v = name() + tmpl.substr(1);
    auto h = port(v);
    (void)bb().write(h, bb().read_as<std::int64_t>(h)->value + 1);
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
                         {"./out/gain_seen", Type::float64, "gain parameter as step() saw it"}},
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
  return run_component(o, std::move(c), std::move(comp));
}

#include "remote.hpp"

#include <map>
#include <thread>
#include <unistd.h>

namespace fb::remote {

using namespace std::chrono_literals;

namespace {

Sample to_sample(const fb_dds_Variable &v) {
  Sample s;
  s.name = dds::get(v.name);
  s.type = dds::type_of(v.value);
  if (v.value._d == fb_dds_KIND_BLOB)
    s.value = BlobRef{v.value._u.blob.data._length, 0};
  else
    (void)dds::from_dds(v.value, s.value); // a kind it does not know: no value
  s.seq = v.seq;
  s.stamp_ns = v.stamp_ns;
  s.writer = dds::get(v.writer);
  s.writer_pid = v.writer_pid;
  return s;
}

ComponentState state_of(fb_dds_CompState s) {
  switch (s) {
  case fb_dds_COMP_INACTIVE:
    return ComponentState::inactive;
  case fb_dds_COMP_ACTIVE:
    return ComponentState::active;
  case fb_dds_COMP_DEACTIVATING:
    return ComponentState::deactivating;
  case fb_dds_COMP_CRASHED:
    return ComponentState::crashed;
  case fb_dds_COMP_ERROR:
    return ComponentState::error;
  default:
    return ComponentState::not_running;
  }
}

} // namespace

Result<std::unique_ptr<Client>> Client::open(const dds::Options &o, const std::string &blackboard,
                                             std::chrono::milliseconds wait) {
  auto link = dds::open(o);
  if (!link)
    return link.error();
  std::unique_ptr<Client> c(new Client);
  c->link_ = *link;
  c->bb_ = blackboard;
  c->me_ = dds::origin_id("fbctl");
  dds_qos_t *qc = dds::qos_command(), *qs = dds::qos_state(), *qb = dds::qos_bridge();
  c->w_cmd_ = dds_create_writer(link->participant, link->command, qc, nullptr);
  c->r_reply_ = dds_create_reader(link->participant, link->reply, qc, nullptr);
  c->r_comp_ = dds_create_reader(link->participant, link->component, qs, nullptr);
  c->r_bridge_ = dds_create_reader(link->participant, link->bridge, qb, nullptr);
  for (auto *q : {qc, qs, qb})
    dds_delete_qos(q);
  // A read-only member (scripts/dds-security NAME:ro) may not write commands: its security
  // plugin refuses the writer, and it can still follow what the bridges publish.
  c->read_only_ = !o.security.empty() && c->w_cmd_ < 0;
  c->ws_reply_ = dds_create_waitset(link->participant);
  dds_waitset_attach(c->ws_reply_, dds_create_readcondition(c->r_reply_, DDS_ANY_STATE), 0);
  // The bridge's fb_bridge sample is transient-local: it arrives as soon as we match.
  auto end = std::chrono::steady_clock::now() + wait;
  for (;;) {
    for (auto &b : c->bridges())
      if (b.blackboard == blackboard && b.alive) {
        // And our command writer must have matched its reader, or the first command is lost.
        dds_publication_matched_status_t pm;
        dds_subscription_matched_status_t sm;
        dds_get_publication_matched_status(c->w_cmd_, &pm);
        dds_get_subscription_matched_status(c->r_reply_, &sm);
        if (c->read_only_ || (pm.current_count > 0 && sm.current_count > 0)) {
          c->bridge_ = b.origin;
          return c;
        }
      }
    if (std::chrono::steady_clock::now() >= end)
      break;
    std::this_thread::sleep_for(10ms);
  }
  return Error{Errc::no_daemon, "no fb-bridge for blackboard '" + blackboard +
                                    "' answered on DDS domain " + std::to_string(o.domain) +
                                    (o.loopback ? " (loopback)" : "")};
}

Client::~Client() {
  if (link_.participant > 0)
    dds_delete(link_.participant);
}

std::vector<BridgeInfo> Client::bridges() {
  std::vector<BridgeInfo> out;
  dds::read_all<fb_dds_Bridge>(
      r_bridge_, fb_dds_Bridge_desc, [&](const fb_dds_Bridge &b, const dds_sample_info_t &i) {
        BridgeInfo x;
        x.origin = dds::get(b.origin);
        x.blackboard = dds::get(b.blackboard);
        x.host = dds::get(b.host);
        x.pid = b.pid;
        x.alive = i.instance_state == DDS_IST_ALIVE;
        x.published = b.published, x.received = b.received, x.rejected = b.rejected;
        x.components = b.components;
        for (std::uint32_t k = 0; k < b.allow_write._length; ++k)
          x.allow_write.push_back(dds::get(b.allow_write._buffer[k]));
        out.push_back(x);
      });
  return out;
}

Status Client::command(int verb, const std::string &name, const std::string &name2, const Value *v,
                       const std::vector<std::pair<std::string, double>> &params, double gain,
                       double offset, std::vector<Sample> *vars) {
  if (read_only_)
    return {Errc::refused, "this member's permissions (--security) do not let it send commands: "
                           "a read-only member can watch, ps and tree"};
  auto cmd = std::make_unique<fb_dds_Command>();
  std::memset(cmd.get(), 0, sizeof *cmd);
  dds::put(cmd->blackboard, bb_);
  dds::put(cmd->from, me_);
  cmd->id = next_id_++;
  cmd->verb = fb_dds_CommandVerb(verb);
  dds::put(cmd->name, name);
  dds::put(cmd->name2, name2);
  if (v && !dds::to_dds(*v, cmd->value))
    return {Errc::invalid_argument, "this value cannot be sent"};
  std::vector<fb_dds_Param> ps(params.size());
  for (std::size_t i = 0; i < params.size(); ++i) {
    dds::put(ps[i].name, params[i].first);
    ps[i].value = params[i].second;
  }
  cmd->params = {std::uint32_t(ps.size()), std::uint32_t(ps.size()), ps.data(), false};
  cmd->gain = gain;
  cmd->offset = offset;
  // Sent again every 500 ms until answered: the bridge answers a repeat without acting twice.
  auto end = std::chrono::steady_clock::now() + 5s;
  while (std::chrono::steady_clock::now() < end) {
    if (dds_write(w_cmd_, cmd.get()) != DDS_RETCODE_OK)
      return {Errc::system, "cannot send the command over DDS"};
    auto retry = std::chrono::steady_clock::now() + 500ms;
    for (auto now = std::chrono::steady_clock::now(); now < retry;
         now = std::chrono::steady_clock::now()) {
      // Woken by the reply's arrival (or any reply: others' are skipped below).
      dds_waitset_wait(ws_reply_, nullptr, 0,
                       std::chrono::duration_cast<std::chrono::nanoseconds>(retry - now).count());
      void *samples[8] = {};
      dds_sample_info_t info[8];
      int n = dds_take(r_reply_, samples, info, 8, 8);
      for (int i = 0; i < n; ++i) {
        auto *r = static_cast<fb_dds_Reply *>(samples[i]);
        if (!info[i].valid_data || dds::get(r->from) != me_ || r->id != cmd->id)
          continue;
        int code = r->code;
        std::string msg = dds::get(r->message);
        if (vars)
          for (std::uint32_t k = 0; k < r->variables._length; ++k)
            vars->push_back(to_sample(r->variables._buffer[k]));
        dds_return_loan(r_reply_, samples, n);
        switch (code) {
        case 0:
          return {};
        case 2:
          return {Errc::not_found, msg};
        case 3:
          return {Errc::refused, msg};
        case 4:
          return {Errc::no_daemon, msg};
        case 5:
          return {Errc::timeout, msg};
        default:
          return {Errc::invalid_argument, msg};
        }
      }
      if (n > 0)
        dds_return_loan(r_reply_, samples, n);
    }
  }
  return {Errc::timeout, "fb-bridge for '" + bb_ + "' did not answer within 5 s"};
}

Result<std::vector<Sample>> Client::snapshot(const std::string &glob) {
  std::vector<Sample> out;
  if (auto st = command(fb_dds_VERB_SNAPSHOT, glob, "", nullptr, {}, 0, 0, &out); !st)
    return st.error();
  return out;
}
Status Client::set(const std::string &name, const Value &v) {
  return command(fb_dds_VERB_SET, name, "", &v, {}, 0, 0, nullptr);
}
Status Client::activate(const std::string &c,
                        const std::vector<std::pair<std::string, double>> &p) {
  return command(fb_dds_VERB_ACTIVATE, c, "", nullptr, p, 0, 0, nullptr);
}
// force travels as the command's gain (1), which deactivate and disconnect have no other use for.
Status Client::deactivate(const std::string &c, bool force) {
  return command(fb_dds_VERB_DEACTIVATE, c, "", nullptr, {}, force ? 1 : 0, 0, nullptr);
}
Status Client::modulate(const std::string &c,
                        const std::vector<std::pair<std::string, double>> &p) {
  return command(fb_dds_VERB_MODULATE, c, "", nullptr, p, 0, 0, nullptr);
}
Status Client::connect(const std::string &src, const std::string &dst, double gain, double offset) {
  return command(fb_dds_VERB_CONNECT, src, dst, nullptr, {}, gain, offset, nullptr);
}
Status Client::disconnect(const std::string &dst, bool force) {
  return command(fb_dds_VERB_DISCONNECT, "", dst, nullptr, {}, force ? 1 : 0, 0, nullptr);
}

Result<std::vector<ComponentInfo>> Client::components() {
  std::uint32_t announced = 0;
  for (auto &b : bridges())
    if (b.blackboard == bb_ && b.alive)
      announced = std::max(announced, b.components);
  std::vector<ComponentInfo> out;
  auto end = std::chrono::steady_clock::now() + 2s;
  for (;;) {
    out.clear();
    dds::read_all<fb_dds_Component>(
        r_comp_, fb_dds_Component_desc, [&](const fb_dds_Component &c, const dds_sample_info_t &i) {
          if (i.instance_state != DDS_IST_ALIVE || dds::get(c.blackboard) != bb_)
            return;
          ComponentInfo x;
          x.name = dds::get(c.name);
          x.state = state_of(c.state);
          x.pid = c.pid;
          x.alive = c.alive;
          x.freq_hz = c.freq_hz;
          x.activations = c.activations;
          for (std::uint32_t k = 0; k < c.actuators._length; ++k)
            x.actuators.push_back(dds::get(c.actuators._buffer[k]));
          for (std::uint32_t k = 0; k < c.holders._length; ++k)
            x.holders.push_back(
                {dds::get(c.holders._buffer[k].name), c.holders._buffer[k].is_component});
          out.push_back(x);
        });
    // Transient-local history arrives right after matching; wait for as many as announced.
    if (out.size() >= announced || std::chrono::steady_clock::now() >= end)
      break;
    std::this_thread::sleep_for(10ms);
  }
  std::sort(out.begin(), out.end(), [](auto &a, auto &b) { return a.name < b.name; });
  return out;
}

Status Client::watch(const std::vector<std::string> &names,
                     const std::function<bool(const Sample &)> &fn) {
  dds_qos_t *qs = dds::qos_state(), *qx = dds::qos_stream();
  dds_entity_t rs = dds_create_reader(link_.participant, link_.state, qs, nullptr);
  dds_entity_t rx = dds_create_reader(link_.participant, link_.stream, qx, nullptr);
  dds_delete_qos(qs);
  dds_delete_qos(qx);
  dds_entity_t ws = dds_create_waitset(link_.participant);
  dds_waitset_attach(ws, dds_create_readcondition(rs, DDS_ANY_STATE), 0);
  dds_waitset_attach(ws, dds_create_readcondition(rx, DDS_ANY_STATE), 0);
  std::map<std::string, std::uint64_t> shown; // the last seq shown of each name
  // First each name's current value, as a local watch does: a stream (best effort, volatile)
  // that went quiet before we matched would otherwise show nothing until its next write. The
  // readers exist already, so a write after the snapshot still arrives (and one in both once).
  // A read-only member cannot ask: it sees states (transient-local) and the next writes.
  auto done = [&] {
    dds_delete(ws);
    dds_delete(rs);
    dds_delete(rx);
  };
  if (!read_only_)
    for (auto &g : names) {
      auto now = snapshot(g);
      if (!now) {
        done();
        return now.error();
      }
      for (auto &s : *now)
        if (shown.try_emplace(s.name, s.seq).second && !fn(s)) {
          done();
          return {};
        }
    }
  for (;;) {
    dds_waitset_wait(ws, nullptr, 0, DDS_MSECS(500));
    // The liveliness (lease 2 s) of the bridge that answered is what says it is still there: a
    // killed bridge, or its fbd gone, ends the watch instead of leaving it silent forever, and
    // another peer claiming the blackboard (an impostor) neither keeps it going nor feeds it.
    bool alive = false;
    for (auto &b : bridges())
      alive |= b.origin == bridge_ && b.alive;
    if (!alive) {
      done();
      return {Errc::no_daemon,
              "fb-bridge for blackboard '" + bb_ + "' is gone (its DDS liveliness was lost)"};
    }
    for (dds_entity_t r : {rs, rx}) {
      void *samples[16] = {};
      dds_sample_info_t info[16];
      int n = dds_take(r, samples, info, 16, 16);
      bool go_on = true;
      for (int i = 0; i < n && go_on; ++i) {
        auto *v = static_cast<fb_dds_Variable *>(samples[i]);
        if (!info[i].valid_data || dds::get(v->blackboard) != bb_ || dds::get(v->origin) != bridge_)
          continue;
        std::string nm = dds::get(v->name);
        bool want = false;
        for (auto &g : names)
          want |= dds::glob(g, nm);
        // Each write once: the bridge resends a quiet stream's last value (a lost best-effort
        // sample must not leave a stale value), and a state comes on both readers.
        auto [at, fresh] = shown.try_emplace(nm, v->seq);
        if (!fresh && v->seq <= at->second)
          continue;
        at->second = v->seq;
        if (want)
          go_on = fn(to_sample(*v));
      }
      if (n > 0)
        dds_return_loan(r, samples, n);
      if (!go_on) {
        done();
        return {};
      }
    }
  }
}

} // namespace fb::remote

#include "cyclone_transport.hpp"

#include <cstring>

namespace fb::bridge {

namespace {

constexpr std::size_t kMaxListed = 16; // sequence<NameT, 16> of actuators, holders, allow_write
constexpr int kTakeBatch = 16;

// The sample's strings and value; a blob and a vector point into s (keep it alive while out is).
void to_wire(const VariableSample &s, fb_dds_Variable &out) {
  std::memset(&out, 0, sizeof out);
  dds::put(out.blackboard, s.blackboard);
  dds::put(out.name, s.name);
  dds::put(out.origin, s.origin);
  dds::put(out.writer, s.writer);
  out.writer_pid = s.writer_pid;
  out.seq = s.seq;
  out.stamp_ns = s.stamp_ns;
  if (!s.blob) {
    (void)dds::to_dds(s.value, out.value); // none (never written) goes as an empty value
    return;
  }
  const BlobSample &b = *s.blob;
  out.value._d = fb_dds_KIND_BLOB;
  fb_dds_BlobData &d = out.value._u.blob;
  d.width = b.width, d.height = b.height, d.stride = b.stride, d.format = b.format;
  d.capture_ns = b.capture_ns, d.frame = b.frame;
  dds::put(d.encoding, b.encoding);
  d.data._buffer = const_cast<std::uint8_t *>(b.data);
  d.data._length = d.data._maximum = std::uint32_t(b.size);
  d.data._release = false;
}

VariableSample from_wire(const fb_dds_Variable &v) {
  VariableSample s;
  s.blackboard = dds::get(v.blackboard);
  s.name = dds::get(v.name);
  s.origin = dds::get(v.origin);
  s.writer = dds::get(v.writer);
  s.writer_pid = v.writer_pid;
  s.seq = v.seq;
  s.stamp_ns = v.stamp_ns;
  if (v.value._d == fb_dds_KIND_BLOB) {
    const fb_dds_BlobData &d = v.value._u.blob;
    s.blob = BlobSample{d.width,      d.height, d.stride,       d.format,      dds::get(d.encoding),
                        d.capture_ns, d.frame,  d.data._buffer, d.data._length};
  } else if (dds::type_of(v.value) != Type::none) {
    s.malformed = !dds::from_dds(v.value, s.value);
  }
  return s;
}

int wire_state(ComponentState st) {
  switch (st) {
  case ComponentState::active:
    return fb_dds_COMP_ACTIVE;
  case ComponentState::deactivating:
    return fb_dds_COMP_DEACTIVATING;
  case ComponentState::crashed:
    return fb_dds_COMP_CRASHED;
  case ComponentState::inactive:
    return fb_dds_COMP_INACTIVE;
  case ComponentState::error:
    return fb_dds_COMP_ERROR;
  default:
    return fb_dds_COMP_GONE;
  }
}

template <class F> void drain(dds_entity_t r, F &&f) {
  for (;;) {
    void *samples[kTakeBatch] = {};
    dds_sample_info_t info[kTakeBatch];
    int n = dds_take(r, samples, info, kTakeBatch, kTakeBatch);
    if (n <= 0)
      return;
    for (int i = 0; i < n; ++i)
      if (info[i].valid_data)
        f(samples[i]);
    dds_return_loan(r, samples, n);
  }
}

} // namespace

Result<std::unique_ptr<CycloneTransport>> CycloneTransport::open(const dds::Options &o,
                                                                 const std::string &blackboard,
                                                                 std::vector<std::string> ros2,
                                                                 bool subscribe) {
  auto link = dds::open(o);
  if (!link)
    return link.error();
  std::unique_ptr<CycloneTransport> t(new CycloneTransport);
  t->link_ = *link;
  t->subscribe_ = subscribe;
  dds_entity_t p = link->participant;
  dds_qos_t *qs = dds::qos_state(), *qx = dds::qos_stream(), *qb = dds::qos_bridge(),
            *qc = dds::qos_command();
  t->w_state_ = dds_create_writer(p, link->state, qs, nullptr);
  t->w_stream_ = dds_create_writer(p, link->stream, qx, nullptr);
  t->w_comp_ = dds_create_writer(p, link->component, qs, nullptr);
  t->w_bridge_ = dds_create_writer(p, link->bridge, qb, nullptr);
  t->w_reply_ = dds_create_writer(p, link->reply, qc, nullptr);
  dds::limit_command_reader(qc);
  t->r_cmd_ = dds_create_reader(p, link->command, qc, nullptr);
  // Forget a peer's stale instances 30 s after its writers went.
  dds_qset_reader_data_lifecycle(qb, DDS_SECS(30), DDS_SECS(30));
  dds::limit_peer_reader(qb);
  t->r_bridge_ = dds_create_reader(p, link->bridge, qb, nullptr);
  for (auto *q : {qs, qx, qb, qc})
    dds_delete_qos(q);
  t->waitset_ = dds_create_waitset(p);
  dds_entity_t cond = dds_create_readcondition(t->r_cmd_, DDS_ANY_STATE);
  for (auto e : {t->w_state_, t->w_stream_, t->w_comp_, t->w_bridge_, t->w_reply_, t->r_cmd_,
                 t->r_bridge_, t->waitset_, cond})
    if (e < 0)
      return Error{Errc::system,
                   std::string("cannot create the DDS readers and writers: ") + dds_strretcode(e)};
  dds_waitset_attach(t->waitset_, cond, t->r_cmd_);
  if (!ros2.empty()) {
    CycloneTransport *me = t.get();
    t->ros2_ =
        std::make_unique<Ros2Topics>(p, blackboard, std::move(ros2), [me](const VariableSample &s) {
          if (me->on_var_)
            me->on_var_(s);
        });
  }
  dds::on_undeserialisable(
      [](void *self, std::string_view line) {
        auto *me = static_cast<CycloneTransport *>(self);
        std::lock_guard lk(me->bad_mu_);
        ++me->bad_;
        auto at = line.find("deserialization"); // the GUID before it says little to people
        me->bad_last_.assign(line.substr(at == line.npos ? 0 : at, 200));
        while (!me->bad_last_.empty() &&
               (me->bad_last_.back() == '\n' || me->bad_last_.back() == ' '))
          me->bad_last_.pop_back();
      },
      t.get());
  return t;
}

CycloneTransport::~CycloneTransport() {
  dds::on_undeserialisable(nullptr, nullptr);
  if (link_.participant > 0)
    dds_delete(link_.participant); // its readers first: no listener runs after this
  ros2_.reset();
}

void CycloneTransport::on_variable(std::function<void(const VariableSample &)> f) {
  on_var_ = std::move(f);
}

void CycloneTransport::on_data(dds_entity_t reader, void *self) {
  auto *me = static_cast<CycloneTransport *>(self);
  drain(reader, [me](void *p) { me->on_var_(from_wire(*static_cast<fb_dds_Variable *>(p))); });
}

void CycloneTransport::start() {
  if (!on_var_ || r_state_ || !subscribe_)
    return;
  dds_listener_t *l = dds_create_listener(this);
  dds_lset_data_available(l, on_data);
  dds_qos_t *qs = dds::qos_state(), *qx = dds::qos_stream();
  dds::limit_variable_reader(qs);
  dds::limit_variable_reader(qx);
  r_state_ = dds_create_reader(link_.participant, link_.state, qs, l);
  r_stream_ = dds_create_reader(link_.participant, link_.stream, qx, l);
  dds_delete_qos(qs);
  dds_delete_qos(qx);
  dds_delete_listener(l);
}

bool CycloneTransport::publish(const VariableSample &s, bool state) {
  if (ros2_ && ros2_->wanted(s.name))
    ros2_->publish(s);
  fb_dds_Variable v;
  to_wire(s, v);
  return dds_write(state ? w_state_ : w_stream_, &v) == DDS_RETCODE_OK;
}

void CycloneTransport::retire(const VariableSample &key, bool state) {
  fb_dds_Variable v;
  to_wire(key, v);
  (void)dds_dispose(state ? w_state_ : w_stream_, &v); // lost: a peer also ages it out
}

void CycloneTransport::publish_component(const ComponentSample &c) {
  fb_dds_Component s;
  std::memset(&s, 0, sizeof s);
  dds::put(s.blackboard, c.blackboard);
  dds::put(s.name, c.name);
  dds::put(s.origin, c.origin);
  s.state = fb_dds_CompState(wire_state(c.state));
  s.pid = c.pid;
  s.alive = c.alive;
  s.freq_hz = c.freq_hz;
  s.activations = c.activations;
  fb_dds_NameT acts[kMaxListed];
  fb_dds_Holder hold[kMaxListed];
  std::size_t na = std::min(kMaxListed, c.actuators.size()),
              nh = std::min(kMaxListed, c.holders.size());
  for (std::size_t i = 0; i < na; ++i)
    dds::put(acts[i], c.actuators[i]);
  for (std::size_t i = 0; i < nh; ++i) {
    std::memset(&hold[i], 0, sizeof hold[i]);
    dds::put(hold[i].name, c.holders[i].first);
    hold[i].is_component = c.holders[i].second;
  }
  s.actuators = {std::uint32_t(na), std::uint32_t(na), acts, false};
  s.holders = {std::uint32_t(nh), std::uint32_t(nh), hold, false};
  dds::put(s.contract, c.contract);
  (void)dds_write(w_comp_, &s); // lost: the next change sends it again
}

void CycloneTransport::retire_component(const std::string &blackboard, const std::string &name) {
  fb_dds_Component key;
  std::memset(&key, 0, sizeof key);
  dds::put(key.blackboard, blackboard);
  dds::put(key.name, name);
  (void)dds_dispose(w_comp_, &key); // lost: a peer also ages it out
}

namespace {
void bridge_to_wire(const BridgeSample &b, fb_dds_Bridge &s, fb_dds_NameT (&allow)[kMaxListed]) {
  std::memset(&s, 0, sizeof s);
  dds::put(s.origin, b.origin);
  dds::put(s.blackboard, b.blackboard);
  dds::put(s.host, b.host);
  s.pid = b.pid;
  s.started_ns = b.started_ns;
  s.published = b.published;
  s.received = b.received;
  s.rejected = b.rejected;
  s.components = b.components;
  std::size_t n = std::min(kMaxListed, b.allow_write.size());
  for (std::size_t i = 0; i < n; ++i)
    dds::put(allow[i], b.allow_write[i]);
  s.allow_write = {std::uint32_t(n), std::uint32_t(n), allow, false};
}
} // namespace

void CycloneTransport::publish_bridge(const BridgeSample &b) {
  fb_dds_Bridge s;
  fb_dds_NameT allow[kMaxListed];
  bridge_to_wire(b, s, allow);
  (void)dds_write(w_bridge_, &s); // lost: sent again every second
}

void CycloneTransport::withdraw_bridge(const BridgeSample &b) {
  fb_dds_Bridge s;
  fb_dds_NameT allow[kMaxListed];
  bridge_to_wire(b, s, allow);
  (void)dds_unregister_instance(w_bridge_, &s); // lost: the peers see it go silent
}

void CycloneTransport::reply(const ReplySample &r) {
  fb_dds_Reply rep;
  std::memset(&rep, 0, sizeof rep);
  dds::put(rep.from, r.from);
  rep.id = r.id;
  dds::put(rep.blackboard, r.blackboard);
  rep.code = r.code;
  dds::put(rep.message, r.message);
  std::vector<fb_dds_Variable> vars(r.variables.size());
  for (std::size_t i = 0; i < vars.size(); ++i)
    to_wire(r.variables[i], vars[i]); // vectors point into r, alive for the write
  rep.variables = {std::uint32_t(vars.size()), std::uint32_t(vars.size()), vars.data(), false};
  (void)dds_write(w_reply_, &rep); // lost: the client times out and asks again
}

std::vector<CommandSample> CycloneTransport::take_commands(std::chrono::milliseconds wait) {
  std::vector<CommandSample> out;
  dds_waitset_wait(waitset_, nullptr, 0, DDS_MSECS(wait.count()));
  drain(r_cmd_, [&](void *p) {
    const auto &c = *static_cast<fb_dds_Command *>(p);
    CommandSample s;
    s.blackboard = dds::get(c.blackboard);
    s.from = dds::get(c.from);
    s.id = c.id;
    s.verb = int(c.verb);
    s.name = dds::get(c.name);
    s.name2 = dds::get(c.name2);
    if (!dds::from_dds(c.value, s.value))
      s.value = Value{};
    for (std::uint32_t i = 0; i < c.params._length; ++i)
      s.params.emplace_back(dds::get(c.params._buffer[i].name), c.params._buffer[i].value);
    s.gain = c.gain;
    s.offset = c.offset;
    out.push_back(std::move(s));
  });
  return out;
}

std::vector<Peer> CycloneTransport::peers() {
  std::vector<Peer> out;
  dds::read_all<fb_dds_Bridge>(r_bridge_, fb_dds_Bridge_desc,
                               [&](const fb_dds_Bridge &b, const dds_sample_info_t &i) {
                                 out.push_back({dds::get(b.origin), dds::get(b.blackboard),
                                                i.instance_state == DDS_IST_ALIVE});
                               });
  return out;
}

std::uint64_t CycloneTransport::undecodable(std::string &last) {
  std::lock_guard lk(bad_mu_);
  struct R {
    dds_entity_t r;
    const char *what;
  };
  for (R r : {R{r_state_, "fb_variable_state"}, R{r_stream_, "fb_variable_stream"},
              R{r_cmd_, "fb_command"}, R{r_bridge_, "fb_bridge"}}) {
    dds_sample_rejected_status_t st{};
    if (r.r > 0 && dds_get_sample_rejected_status(r.r, &st) == DDS_RETCODE_OK &&
        st.total_count_change > 0) {
      bad_ += st.total_count_change;
      bad_last_ = std::string("the reader's resource limit on ") + r.what + " (" +
                  (st.last_reason == DDS_REJECTED_BY_INSTANCES_LIMIT ? "instances" : "samples") +
                  ")";
    }
  }
  last = bad_last_;
  return bad_;
}

} // namespace fb::bridge

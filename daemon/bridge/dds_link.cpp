#include "dds_link.hpp"

#include <cstdio>
#include <cstdlib>
#include <fnmatch.h>
#include <openssl/crypto.h>
#include <unistd.h>

namespace fb::dds {

namespace {
dds_qos_t *base(dds_reliability_kind_t rel, dds_durability_kind_t dur, int depth) {
  dds_qos_t *q = dds_create_qos();
  dds_qset_reliability(q, rel, DDS_SECS(1));
  dds_qset_durability(q, dur);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
  // A sample's data may be up to a 4 MiB image: let Cyclone size its buffers from the sample.
  return q;
}
// The participant's QoS with the security plugins and the member's files; error: what is missing.
Result<dds_qos_t *> security_qos(const std::string &dir) {
  const std::string plugins = FB_DDS_SECURITY_DIR;
  if (plugins.empty())
    return Error{Errc::not_found, "--security: Cyclone's DDS Security plugins "
                                  "(libdds_security_auth.so) were not found at build time"};
  std::string abs = dir;
  if (char *r = realpath(dir.c_str(), nullptr)) {
    abs = r;
    std::free(r);
  }
  for (const char *f : kSecurityFiles)
    if (access((abs + "/" + f).c_str(), R_OK) != 0)
      return Error{Errc::not_found, "--security " + dir + ": no readable " + f +
                                        " (expected a member's folder from scripts/dds-security)"};
  dds_qos_t *q = dds_create_qos();
  auto file = [&](const char *f) { return "file:" + abs + "/" + f; };
  struct P {
    const char *key;
    std::string value;
  };
  for (const P &p : {P{"dds.sec.auth.library.path", plugins + "/libdds_security_auth.so"},
                     P{"dds.sec.auth.library.init", "init_authentication"},
                     P{"dds.sec.auth.library.finalize", "finalize_authentication"},
                     P{"dds.sec.auth.identity_ca", file("ca.pem")},
                     P{"dds.sec.auth.identity_certificate", file("identity.pem")},
                     P{"dds.sec.auth.private_key", file("identity_key.pem")},
                     P{"dds.sec.crypto.library.path", plugins + "/libdds_security_crypto.so"},
                     P{"dds.sec.crypto.library.init", "init_crypto"},
                     P{"dds.sec.crypto.library.finalize", "finalize_crypto"},
                     P{"dds.sec.access.library.path", plugins + "/libdds_security_ac.so"},
                     P{"dds.sec.access.library.init", "init_access_control"},
                     P{"dds.sec.access.library.finalize", "finalize_access_control"},
                     P{"dds.sec.access.permissions_ca", file("ca.pem")},
                     P{"dds.sec.access.governance", file("governance.p7s")},
                     P{"dds.sec.access.permissions", file("permissions.p7s")}})
    dds_qset_prop(q, p.key, p.value.c_str());
  return q;
}
} // namespace

dds_qos_t *qos_state() {
  return base(DDS_RELIABILITY_RELIABLE, DDS_DURABILITY_TRANSIENT_LOCAL, 1);
}
dds_qos_t *qos_stream() {
  return base(DDS_RELIABILITY_BEST_EFFORT, DDS_DURABILITY_VOLATILE, 1);
}
dds_qos_t *qos_bridge() {
  dds_qos_t *q = qos_state();
  dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, DDS_SECS(2));
  return q;
}
dds_qos_t *qos_command() {
  return base(DDS_RELIABILITY_RELIABLE, DDS_DURABILITY_VOLATILE, 64);
}

void limit_variable_reader(dds_qos_t *q) {
  dds_qset_resource_limits(q, kMaxVariableInstances, kMaxVariableInstances, 1);
  // Our own writes never reach our readers, so a sample claiming our origin is someone else's.
  dds_qset_ignorelocal(q, DDS_IGNORELOCAL_PARTICIPANT);
}
void limit_peer_reader(dds_qos_t *q) {
  dds_qset_resource_limits(q, kMaxPeerInstances, kMaxPeerInstances, 1);
}
void limit_command_reader(dds_qos_t *q) {
  dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_resource_limits(q, kMaxCommands, 1, kMaxCommands);
}

Result<Link> open(const Options &o) {
  Link l;
  if (o.domain > 230)
    return Error{Errc::invalid_argument,
                 "bad --domain " + std::to_string(o.domain) + ": expected 0..230"};
  if (o.loopback) {
    dds_entity_t d = dds_create_domain(dds_domainid_t(o.domain), kLoopbackConfig);
    if (d < 0 && d != DDS_RETCODE_PRECONDITION_NOT_MET) // not_met: the domain exists already
      return Error{Errc::system,
                   std::string("cannot create the loopback DDS domain: ") + dds_strretcode(d)};
  }
  dds_qos_t *pq = nullptr;
  if (!o.security.empty()) {
    // The plugins use OpenSSL on Cyclone's threads, which may still run while a process exits
    // (fbctl ends on exit()): OpenSSL's own exit-time cleanup would pull it from under them.
    OPENSSL_init_crypto(OPENSSL_INIT_NO_ATEXIT, nullptr);
    auto q = security_qos(o.security);
    if (!q)
      return q.error();
    pq = *q;
  }
  l.participant = dds_create_participant(dds_domainid_t(o.domain), pq, nullptr);
  if (pq)
    dds_delete_qos(pq);
  if (l.participant < 0)
    return Error{Errc::system,
                 o.security.empty()
                     ? std::string("cannot create a DDS participant (check CYCLONEDDS_URI): ") +
                           dds_strretcode(l.participant)
                     : "--security " + o.security +
                           ": Cyclone refused the identity or permissions (" +
                           dds_strretcode(l.participant) + "; its log above says which)"};
  struct T {
    dds_entity_t &t;
    const dds_topic_descriptor_t *d;
    const char *name;
  };
  for (T t : {T{l.state, &fb_dds_Variable_desc, "fb_variable_state"},
              T{l.stream, &fb_dds_Variable_desc, "fb_variable_stream"},
              T{l.component, &fb_dds_Component_desc, "fb_component"},
              T{l.bridge, &fb_dds_Bridge_desc, "fb_bridge"},
              T{l.command, &fb_dds_Command_desc, "fb_command"},
              T{l.reply, &fb_dds_Reply_desc, "fb_reply"}}) {
    t.t = dds_create_topic(l.participant, t.d, t.name, nullptr, nullptr);
    if (t.t < 0) {
      dds_delete(l.participant);
      return Error{Errc::system,
                   std::string("cannot create DDS topic ") + t.name + ": " + dds_strretcode(t.t)};
    }
  }
  return l;
}

bool to_dds(const Value &v, fb_dds_VarValue &out) {
  std::memset(&out, 0, sizeof out);
  switch (v.index()) {
  case 1:
    out._d = fb_dds_KIND_BOOL, out._u.b = std::get<bool>(v);
    return true;
  case 2:
    out._d = fb_dds_KIND_INT64, out._u.i = std::get<std::int64_t>(v);
    return true;
  case 3:
    out._d = fb_dds_KIND_FLOAT64, out._u.d = std::get<double>(v);
    return true;
  case 4:
    out._d = fb_dds_KIND_STRING, put(out._u.s, std::get<std::string>(v));
    return true;
  case 5: {
    auto &vec = const_cast<std::vector<double> &>(std::get<std::vector<double>>(v));
    out._d = fb_dds_KIND_VECTOR;
    out._u.v._length = out._u.v._maximum = std::uint32_t(vec.size());
    out._u.v._buffer = vec.data();
    out._u.v._release = false;
    return true;
  }
  default:
    return false;
  }
}

Type type_of(const fb_dds_VarValue &in) {
  switch (in._d) {
  case fb_dds_KIND_BOOL:
    return Type::boolean;
  case fb_dds_KIND_INT64:
    return Type::int64;
  case fb_dds_KIND_FLOAT64:
    return Type::float64;
  case fb_dds_KIND_STRING:
    return Type::string;
  case fb_dds_KIND_VECTOR:
    return Type::vector;
  case fb_dds_KIND_BLOB:
    return Type::blob;
  default:
    return Type::none;
  }
}

bool from_dds(const fb_dds_VarValue &in, Value &out) {
  switch (in._d) {
  case fb_dds_KIND_BOOL:
    out = bool(in._u.b);
    return true;
  case fb_dds_KIND_INT64:
    out = std::int64_t(in._u.i);
    return true;
  case fb_dds_KIND_FLOAT64:
    out = in._u.d;
    return true;
  case fb_dds_KIND_STRING:
    out = get(in._u.s);
    return true;
  case fb_dds_KIND_VECTOR:
    if (in._u.v._length > kMaxVectorLen)
      return false;
    out = std::vector<double>(in._u.v._buffer, in._u.v._buffer + in._u.v._length);
    return true;
  default:
    return false;
  }
}

std::string origin_id(std::string_view blackboard) {
  char host[64] = "";
  gethostname(host, sizeof host - 1);
  std::string id =
      std::string(host) + ":" + std::string(blackboard) + ":" + std::to_string(getpid());
  return id.substr(0, 63);
}

namespace {
void (*g_bad)(void *, std::string_view) = nullptr;
void *g_bad_arg = nullptr;
void log_sink(void *, const dds_log_data_t *d) {
  std::string_view m(d->message, d->size);
  if (g_bad && m.find("deserialization") != std::string_view::npos &&
      m.find("failed") != std::string_view::npos)
    return g_bad(g_bad_arg, m);
  std::fwrite(d->message, 1, d->size, stderr);
}
} // namespace

void on_undeserialisable(void (*f)(void *, std::string_view), void *arg) {
  dds_set_log_sink(nullptr, nullptr); // synchronous: no thread still runs the old callback
  g_bad = f, g_bad_arg = arg;
  if (f)
    dds_set_log_sink(log_sink, nullptr);
}

bool glob(std::string_view pattern, std::string_view s) {
  return fnmatch(std::string(pattern).c_str(), std::string(s).c_str(), 0) == 0;
}

} // namespace fb::dds

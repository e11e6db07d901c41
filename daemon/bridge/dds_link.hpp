// The pieces fb-bridge and fbctl --remote share: the participant (with the loopback
// configuration when asked), the six topics with their QoS (see followball.idl), and
// conversions between blackboard values and their DDS form.
#pragma once

#include <dds/dds.h>

#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "fb/result.hpp"
#include "fb/types.hpp"
#include "followball.h"

namespace fb::dds {

struct Options {
  std::uint32_t domain = 0;
  bool loopback =
      false; // the shipped loopback.xml; otherwise $CYCLONEDDS_URI or Cyclone's defaults
  // DDS Security: a member's folder from scripts/dds-security (identity.pem, identity_key.pem,
  // ca.pem, governance.p7s, permissions.p7s). Empty: no security. With it, only members of the
  // same team CA see or reach this participant, each only on the topics its permissions grant,
  // and every sample is encrypted.
  std::string security;
};

// The files a member's folder must hold (scripts/dds-security makes them).
inline constexpr const char *kSecurityFiles[] = {"identity.pem", "identity_key.pem", "ca.pem",
                                                 "governance.p7s", "permissions.p7s"};

// The loopback configuration (loopback.xml, compiled in).
extern const char *const kLoopbackConfig;

struct Link {
  dds_entity_t participant = 0;
  dds_entity_t state = 0, stream = 0, component = 0, bridge = 0, command = 0, reply = 0; // topics
};

// Creates the domain and participant, and the topics. Error: the reason, for people.
Result<Link> open(const Options &o);

// QoS of each topic (caller deletes with dds_delete_qos).
dds_qos_t *qos_state();   // reliable, transient-local, keep-last 1
dds_qos_t *qos_stream();  // best-effort, volatile, keep-last 1
dds_qos_t *qos_bridge();  // as state, plus liveliness automatic 2 s
dds_qos_t *qos_command(); // reliable, volatile, keep-last 64

// What a bridge's readers may hold, whatever peers send (a flood of names is a flood of
// instances, each kept while its writer lives): beyond it Cyclone rejects the sample, the reader's
// SAMPLE_REJECTED status counts it (the bridge adds it to Bridge/rejected), and a reliable
// writer must resend it: a flooding peer slows itself, not the bridge. Commands are kept all (none
// is overwritten unseen under a flood) up to kMaxCommands.
inline constexpr std::int32_t kMaxVariableInstances = 4096; // 4 peers' full blackboards
inline constexpr std::int32_t kMaxPeerInstances = 1024;
inline constexpr std::int32_t kMaxCommands = 256;
void limit_variable_reader(dds_qos_t *q);
void limit_peer_reader(dds_qos_t *q);
void limit_command_reader(dds_qos_t *q);

template <std::size_t N> void put(char (&dst)[N], std::string_view s) {
  std::size_t n = std::min(s.size(), N - 1);
  std::memcpy(dst, s.data(), n);
  dst[n] = 0;
}
template <std::size_t N> std::string get(const char (&src)[N]) {
  return std::string(src, strnlen(src, N));
}

// Scalars, strings and vectors (blobs are the bridge's business). The vector case points into v:
// keep v alive while the sample is in use.
bool to_dds(const Value &v, fb_dds_VarValue &out);
// false: a kind the blackboard has no type for, or a blob.
bool from_dds(const fb_dds_VarValue &in, Value &out);
Type type_of(const fb_dds_VarValue &in);

// "host:blackboard:pid" (cut to 63 bytes).
std::string origin_id(std::string_view blackboard);

// Cyclone drops a sample it cannot deserialise (a malformed or hostile peer) with only a log
// line; no status tells the reader. This routes Cyclone's log through f for those lines (f runs on
// Cyclone's receive thread: keep it short) and every other line to stderr as before. nullptr
// restores Cyclone's own sink.
void on_undeserialisable(void (*f)(void *arg, std::string_view line), void *arg);

// Every sample a reader holds, read (not taken: the reader keeps them), each given to
// f(const T &sample, const dds_sample_info_t &) with valid data only. A fixed batch would leave
// the rest unseen: 200 fake peer announcements blinded a bridge that read 64. The batch doubles
// until it holds them all, in buffers of our own (Cyclone's loan of a reader is one cached
// buffer, and growing it between reads corrupted the heap).
template <class T, class F>
int read_all(dds_entity_t reader, const dds_topic_descriptor_t &desc, F &&f) {
  for (std::size_t batch = 64;; batch *= 2) {
    std::vector<T> store(batch);
    std::memset(static_cast<void *>(store.data()), 0, batch * sizeof(T));
    std::vector<void *> ptrs(batch);
    for (std::size_t i = 0; i < batch; ++i)
      ptrs[i] = &store[i];
    std::vector<dds_sample_info_t> info(batch);
    const int n = dds_read(reader, ptrs.data(), info.data(), batch, std::uint32_t(batch));
    const bool more = n == int(batch) && batch < (1u << 16);
    for (int i = 0; i < n && !more; ++i)
      if (info[std::size_t(i)].valid_data)
        f(store[std::size_t(i)], info[std::size_t(i)]);
    for (auto &x : store)
      dds_sample_free(&x, &desc, DDS_FREE_CONTENTS);
    if (!more)
      return n;
  }
}

// fnmatch without flags: '*' matches '/' too, as Blackboard::list does.
bool glob(std::string_view pattern, std::string_view s);

} // namespace fb::dds

// fb-bad-sample DOMAIN LOOPBACK_XML COUNT: a hostile DDS peer for bridge_test. Writes COUNT
// samples on fb_command that no reader of followball.idl can deserialise, then stays (so
// reliable delivery can retransmit) until killed or 30 s have passed.
#include <dds/dds.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include "bad_sample.h"

int main(int argc, char **argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: fb-bad-sample DOMAIN LOOPBACK_XML COUNT\n");
    return 2;
  }
  std::ifstream f(argv[2]);
  std::stringstream xml;
  xml << f.rdbuf();
  auto domain = dds_domainid_t(std::atoi(argv[1]));
  if (dds_create_domain(domain, xml.str().c_str()) < 0)
    return 1;
  dds_entity_t p = dds_create_participant(domain, nullptr, nullptr);
  dds_entity_t t = dds_create_topic(p, &fb_dds_Command_desc, "fb_command", nullptr, nullptr);
  dds_qos_t *q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 64);
  dds_entity_t w = dds_create_writer(p, t, q, nullptr);
  dds_delete_qos(q);
  if (p < 0 || t < 0 || w < 0)
    return 1;
  auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  dds_publication_matched_status_t m{};
  while (m.current_count == 0 && std::chrono::steady_clock::now() < until) {
    dds_get_publication_matched_status(w, &m);
    std::this_thread::sleep_for(std::chrono::milliseconds(10)); // polling discovery, not a sync
  }
  if (m.current_count == 0)
    return 3;
  for (int i = 0, n = std::atoi(argv[3]); i < n; ++i) {
    fb_dds_Command c{1000u, std::uint32_t(i)};
    if (dds_write(w, &c) != DDS_RETCODE_OK)
      return 1;
  }
  std::printf("written\n");
  std::fflush(stdout);
  std::this_thread::sleep_until(until);
  return 0;
}

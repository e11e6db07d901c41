/* fb-bench-cyclonedds: Cyclone DDS (C API) on the same 8-byte ping-pong as fb-bench, on
 * loopback (interface 127.0.0.1, no multicast, peer 127.0.0.1), reliable keep-last-1, woken by
 * a waitset.   fb-bench-cyclonedds ROUNDS WARMUP PAYLOAD_BYTES
 * Prints one line: p50 p90 p99 max mean n (microseconds). */
#define _GNU_SOURCE
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "PingPong.h"
#include "dds/dds.h"

static const char *kLoopback =
    "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/>"
    "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
    "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>"
    "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>";

static long long now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static void pin(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu % (int)sysconf(_SC_NPROCESSORS_ONLN), &set);
  sched_setaffinity(0, sizeof set, &set);
}

static int cmp(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static unsigned long long take_one(dds_entity_t rd, dds_entity_t ws) {
  for (;;) {
    void *samples[1] = {NULL};
    dds_sample_info_t info[1];
    int n = dds_take(rd, samples, info, 1, 1);
    if (n > 0) {
      unsigned long long s = ((fbbench_Ping *)samples[0])->seq;
      int valid = info[0].valid_data;
      dds_return_loan(rd, samples, n);
      if (valid)
        return s;
      continue;
    }
    dds_waitset_wait(ws, NULL, 0, DDS_SECS(10));
  }
}

static int run(int is_ping, int rounds, int warmup, unsigned bytes, double *rtt) {
  dds_entity_t pp = dds_create_participant(DDS_DOMAIN_DEFAULT, NULL, NULL);
  if (pp < 0)
    return 2;
  dds_qos_t *q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  dds_entity_t tping = dds_create_topic(pp, &fbbench_Ping_desc, "fbbench_ping", q, NULL);
  dds_entity_t tpong = dds_create_topic(pp, &fbbench_Ping_desc, "fbbench_pong", q, NULL);
  dds_entity_t wr = dds_create_writer(pp, is_ping ? tping : tpong, q, NULL);
  dds_entity_t rd = dds_create_reader(pp, is_ping ? tpong : tping, q, NULL);
  dds_delete_qos(q);
  dds_entity_t ws = dds_create_waitset(pp);
  dds_entity_t rc = dds_create_readcondition(rd, DDS_ANY_STATE);
  dds_waitset_attach(ws, rc, 0);
  /* Matched both ways before the first round. */
  for (;;) {
    dds_publication_matched_status_t pm;
    dds_subscription_matched_status_t sm;
    dds_get_publication_matched_status(wr, &pm);
    dds_get_subscription_matched_status(rd, &sm);
    if (pm.current_count > 0 && sm.current_count > 0)
      break;
    usleep(1000);
  }
  fbbench_Ping msg;
  memset(&msg, 0, sizeof msg);
  msg.payload._length = msg.payload._maximum = bytes > 8 ? bytes - 8 : 0;
  msg.payload._buffer = msg.payload._length ? calloc(1, msg.payload._length) : NULL;
  unsigned long long total = (unsigned long long)(rounds + warmup);
  for (unsigned long long k = 1; k <= total; ++k) {
    if (is_ping) {
      long long t0 = now_ns();
      msg.seq = k;
      dds_write(wr, &msg);
      while (take_one(rd, ws) != k) {
      }
      long long t1 = now_ns();
      if (k > (unsigned long long)warmup)
        rtt[k - (unsigned long long)warmup - 1] = (double)(t1 - t0) / 1000.0;
    } else {
      while (take_one(rd, ws) != k) {
      }
      msg.seq = k;
      dds_write(wr, &msg);
    }
  }
  /* Let the last reply go out before the participant is deleted. */
  if (!is_ping)
    dds_sleepfor(DDS_MSECS(50));
  free(msg.payload._buffer);
  dds_delete(pp);
  return 0;
}

int main(int argc, char **argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: fb-bench-cyclonedds ROUNDS WARMUP PAYLOAD_BYTES\n");
    return 1;
  }
  int rounds = atoi(argv[1]), warmup = atoi(argv[2]);
  unsigned bytes = (unsigned)atoi(argv[3]);
  if (!getenv("CYCLONEDDS_URI"))
    setenv("CYCLONEDDS_URI", kLoopback, 1);
  pid_t echo = fork();
  if (echo == 0) {
    pin(1);
    _exit(run(0, rounds, warmup, bytes, NULL));
  }
  pin(0);
  double *rtt = calloc((size_t)rounds, sizeof(double));
  int rc = run(1, rounds, warmup, bytes, rtt);
  int st = 0;
  waitpid(echo, &st, 0);
  if (rc)
    return rc;
  qsort(rtt, (size_t)rounds, sizeof(double), cmp);
  double sum = 0;
  for (int i = 0; i < rounds; ++i)
    sum += rtt[i];
#define Q(p) rtt[(size_t)((p)*rounds) < (size_t)rounds ? (size_t)((p)*rounds) : (size_t)rounds - 1]
  printf("%.4f %.4f %.4f %.4f %.4f %d\n", Q(0.5), Q(0.9), Q(0.99), rtt[rounds - 1], sum / rounds,
         rounds);
  free(rtt);
  return 0;
}

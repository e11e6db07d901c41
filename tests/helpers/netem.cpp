// fb-netem: a Wi-Fi-grade link on loopback, for the off-board tests and the bench. This kernel
// has no netem qdisc, so every UDP datagram sent on lo is queued to user space (an iptables
// NFQUEUE rule), held for the one-way delay and dropped with the loss probability; both
// directions of a DDS link pass OUTPUT once, so each way gets the delay. It works only in a
// private network namespace (as root): `fb-netem ... -- CMD` makes one and runs CMD in it;
// `--in-place` serves the caller's namespace, which the caller must have made private.
//
// Exit: CMD's status; 1 bad arguments; 77 it cannot run here (not root, no iptables or no
// NFQUEUE in this kernel): one line says which.
#include <arpa/inet.h>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fcntl.h>
#include <linux/netfilter.h>
#include <net/if.h>
#include <poll.h>
#include <random>
#include <sched.h>
#include <string>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include <CLI/CLI.hpp>
extern "C" {
#include <libnetfilter_queue/libnetfilter_queue.h>
}

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kCannot = 77;

struct Options {
  double delay_ms = 50, jitter_ms = 0, loss = 0.05;
  unsigned seed = 1, queue = 7;
  bool in_place = false;
  std::string ready_file;
  std::vector<std::string> cmd;
};

struct Held {
  Clock::time_point due;
  uint32_t id;
};

// The link: what is held, in release order (the jitter never reorders: Wi-Fi's MAC does not).
struct Link {
  const Options &o;
  std::mt19937_64 rng;
  std::deque<Held> held;
  Clock::time_point last_due{};
  nfq_q_handle *q = nullptr;
  unsigned long packets = 0, dropped = 0, max_held = 0;

  void arrive(uint32_t id) {
    ++packets;
    if (std::uniform_real_distribution<double>(0, 1)(rng) < o.loss) {
      ++dropped;
      nfq_set_verdict(q, id, NF_DROP, 0, nullptr);
      return;
    }
    double ms = o.delay_ms + std::uniform_real_distribution<double>(0, o.jitter_ms)(rng);
    auto due = Clock::now() + std::chrono::microseconds(static_cast<long>(ms * 1000));
    last_due = std::max(last_due, due);
    held.push_back({last_due, id});
    max_held = std::max<unsigned long>(max_held, held.size());
  }
  // Releases what is due; the milliseconds until the next release (-1: nothing held).
  int release() {
    auto now = Clock::now();
    while (!held.empty() && held.front().due <= now) {
      nfq_set_verdict(q, held.front().id, NF_ACCEPT, 0, nullptr);
      held.pop_front();
    }
    if (held.empty())
      return -1;
    auto wait = std::chrono::ceil<std::chrono::milliseconds>(held.front().due - now);
    return static_cast<int>(wait.count());
  }
};

int on_packet(nfq_q_handle *, nfgenmsg *, nfq_data *nfa, void *data) {
  if (auto *ph = nfq_get_msg_packet_hdr(nfa))
    static_cast<Link *>(data)->arrive(ntohl(ph->packet_id));
  return 0;
}

bool loopback_up() {
  int s = socket(AF_INET, SOCK_DGRAM, 0);
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, "lo", IFNAMSIZ - 1);
  bool ok = s >= 0 && ioctl(s, SIOCGIFFLAGS, &ifr) == 0;
  ifr.ifr_flags |= IFF_UP | IFF_RUNNING;
  ok = ok && ioctl(s, SIOCSIFFLAGS, &ifr) == 0;
  if (s >= 0)
    close(s);
  return ok;
}

int run(const std::vector<std::string> &argv) {
  pid_t pid = fork();
  if (pid == 0) {
    std::vector<char *> a;
    for (auto &s : argv)
      a.push_back(const_cast<char *>(s.c_str()));
    a.push_back(nullptr);
    execvp(a[0], a.data());
    _exit(127);
  }
  int st = -1;
  return pid > 0 && waitpid(pid, &st, 0) == pid && WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

volatile sig_atomic_t g_stop = 0;
pid_t g_child = -1;
void on_signal(int sig) {
  g_stop = 1;
  if (g_child > 0)
    kill(g_child, sig);
}

int cannot(const char *what) {
  std::fprintf(stderr, "fb-netem: cannot run here: %s (%s)\n", what, std::strerror(errno));
  return kCannot;
}

// Binds the queue, then routes lo's UDP to it (in that order: no datagram waits for nobody).
int serve(const Options &o) {
  Link link{o, std::mt19937_64(o.seed), {}, {}, nullptr};
  nfq_handle *h = nfq_open();
  if (!h)
    return cannot("no netfilter queue socket");
  nfq_bind_pf(h, AF_INET);
  link.q = nfq_create_queue(h, static_cast<uint16_t>(o.queue), &on_packet, &link);
  if (!link.q)
    return cannot("cannot bind the NFQUEUE (is this root, with nfnetlink_queue?)");
  nfq_set_mode(link.q, NFQNL_COPY_META, 0);
  nfq_set_queue_maxlen(link.q, 1 << 16);
  nfnl_rcvbufsiz(nfq_nfnlh(h), 16 << 20);
  std::string q = std::to_string(o.queue);
  if (run({"iptables", "-A", "OUTPUT", "-o", "lo", "-p", "udp", "-j", "NFQUEUE", "--queue-num",
           q}) != 0)
    return cannot("iptables could not add the NFQUEUE rule");
  if (!o.ready_file.empty())
    close(open(o.ready_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644));
  if (!o.cmd.empty()) {
    g_child = fork();
    if (g_child == 0) {
      std::vector<char *> a;
      for (auto &s : o.cmd)
        a.push_back(const_cast<char *>(s.c_str()));
      a.push_back(nullptr);
      execvp(a[0], a.data());
      std::fprintf(stderr, "fb-netem: cannot run %s: %s\n", a[0], std::strerror(errno));
      _exit(127);
    }
  }
  int fd = nfq_fd(h), status = 0;
  std::vector<char> buf(1 << 16);
  while (!g_stop) {
    pollfd p{fd, POLLIN, 0};
    int wait = link.release();
    if (g_child > 0 && (wait < 0 || wait > 20))
      wait = 20; // the child's end is polled
    if (poll(&p, 1, wait) > 0)
      for (ssize_t n; (n = recv(fd, buf.data(), buf.size(), MSG_DONTWAIT)) > 0;)
        nfq_handle_packet(h, buf.data(), static_cast<int>(n));
    int st;
    if (g_child > 0 && waitpid(g_child, &st, WNOHANG) == g_child) {
      status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      break;
    }
  }
  std::fprintf(stderr, "fb-netem: %lu datagrams, %lu dropped, at most %lu held\n", link.packets,
               link.dropped, link.max_held);
  nfq_destroy_queue(link.q);
  nfq_close(h);
  return status;
}

} // namespace

int main(int argc, char **argv) {
  Options o;
  CLI::App app{"fb-netem: delay and drop loopback UDP in a private network namespace"};
  app.add_option("--delay-ms", o.delay_ms, "one-way delay")->check(CLI::Range(0.0, 10000.0));
  app.add_option("--jitter-ms", o.jitter_ms, "added delay, uniform 0..J")
      ->check(CLI::Range(0.0, 1000.0));
  app.add_option("--loss", o.loss, "drop probability per datagram")->check(CLI::Range(0.0, 1.0));
  app.add_option("--seed", o.seed, "the drops' random seed");
  app.add_option("--queue", o.queue, "NFQUEUE number")->check(CLI::Range(0, 65535));
  app.add_option("--ready-file", o.ready_file, "created once datagrams are held");
  app.add_flag("--in-place", o.in_place, "serve this namespace (the caller made it private)");
  app.add_option("cmd", o.cmd, "the command to run in a private namespace")->expected(-1);
  CLI11_PARSE(app, argc, argv);
  if (o.cmd.empty() != o.in_place) {
    std::fprintf(stderr, "fb-netem: give either -- CMD... or --in-place\n");
    return 1;
  }
  if (!o.in_place && unshare(CLONE_NEWNET) != 0)
    return cannot("cannot make a private network namespace (not root?)");
  if (!loopback_up())
    return cannot("cannot bring lo up");
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  return serve(o);
}

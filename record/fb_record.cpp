// fb-record: a blackboard to MCAP (fb/record.hpp), and what a recording holds.
//   fb-record -b NAME -o FILE.mcap [--include GLOB]... [--exclude GLOB]... [--duration S]
//             [--image jpeg|raw] [--jpeg-quality Q] [--image-hz HZ] [--compression zstd|lz4|none]
//   fb-record info FILE        fb-record recover FILE [-o OUT]
// Exit: 0 done, 1 bad input (options, a file that is no MCAP or cannot be written), 2 no such
// file, 4 no blackboard.
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <malloc.h>
#include <sys/stat.h>

#include "fb/blackboard.hpp"
#include "fb/logging.hpp"
#include "fb/usage.hpp"
#include "record_cli.hpp"

using namespace fb;

namespace {
std::atomic<bool> g_stop{false};
} // namespace

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  CLI::App app{"fb-record: record a blackboard to MCAP (ros2 bag, Foxglove and mcap read it)"};
  record::cli::Args a;
  a.rec.blackboard = Blackboard::default_name();
  record::cli::add_options(app, a);
  fb::log::add_level_option(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-record");
  }
  if (a.info->parsed())
    return record::cli::run_info(a.file);
  if (a.recover->parsed())
    return record::cli::run_recover(a.file, a.recover_out, a.force);
  // Chunks and frames are megabytes: malloc would mmap and munmap each one, and every munmap
  // stalls the other threads' page faults (readers that must not miss a write). Keep them.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  std::signal(SIGINT, [](int) { g_stop = true; });
  std::signal(SIGTERM, [](int) { g_stop = true; });
  return record::cli::run_record(a, g_stop);
}

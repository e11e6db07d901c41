#include "record_cli.hpp"

#include <cstdio>
#include <sys/stat.h>

#include "fb/types.hpp"

namespace fb::record::cli {

void add_options(CLI::App &app, Args &a) {
  app.add_option("-b,--blackboard", a.rec.blackboard, "the blackboard to record");
  app.add_option("-o,--output", a.rec.out, "the MCAP file to write");
  app.add_flag("-f,--force", a.force, "overwrite the output file if it exists");
  app.add_option("--include", a.rec.include, "record matching variables (default: all but sys/)");
  app.add_option("--exclude", a.rec.exclude, "do not record matching variables");
  app.add_option("--duration", a.rec.duration_s, "stop after S seconds (default: at SIGINT)")
      ->check(CLI::PositiveNumber);
  app.add_option("--image", a.image, "images as jpeg (foxglove.CompressedImage) or raw")
      ->check(CLI::IsMember({"jpeg", "raw"}));
  app.add_option("--jpeg-quality", a.rec.jpeg_quality, "JPEG quality, 1..100")
      ->check(CLI::Range(1, 100));
  app.add_option("--image-hz", a.rec.image_hz, "at most HZ images a second (default: every one)")
      ->check(CLI::Range(0.1, 1000.0));
  app.add_option("--compression", a.compression, "chunk compression: zstd, lz4 or none")
      ->check(CLI::IsMember({"zstd", "lz4", "none"}));
  app.add_option("--lockstep", a.rec.lockstep_hz,
                 "record as a lockstep subscriber at HZ, after each tick's components (every "
                 "write of a lockstep run; the clock waits for the recorder)")
      ->check(CLI::Range(0.1, 1000.0));
  a.info = app.add_subcommand("info", "what a recording holds (also one never finished)");
  a.info->add_option("file", a.file, "the MCAP file")->required();
  a.recover = app.add_subcommand(
      "recover", "a complete copy of a recording that was cut short or damaged: every intact "
                 "chunk, and a line for each part dropped");
  a.recover->add_option("file", a.file, "the MCAP file")->required();
  a.recover->add_option(
      "-o,--output", a.recover_out,
      "write here (default: FILE.recovered.mcap beside it; FILE itself: in place)");
  a.recover->add_flag("-f,--force", a.force, "overwrite the output file if it exists");
  app.require_subcommand(0, 1);
}

int run_record(Args &a, const std::atomic<bool> &stop) {
  if (a.rec.out.empty()) {
    std::fprintf(stderr, "fb-record: -o FILE.mcap is required (see fb-record --help)\n");
    return 1;
  }
  struct stat st {};
  if (!a.force && ::stat(a.rec.out.c_str(), &st) == 0) {
    std::fprintf(stderr, "fb-record: -o %s: exists (-f overwrites it)\n",
                 printable(a.rec.out).c_str());
    return 1;
  }
  a.rec.jpeg = a.image == "jpeg";
  a.rec.compression = mcap::parse_compression(a.compression).value_or(mcap::Compression::zstd);
  auto r = record(a.rec, stop, [&] {
    std::fprintf(stderr, "fb-record: recording blackboard '%s' to %s\n", a.rec.blackboard.c_str(),
                 a.rec.out.c_str());
  });
  if (!r) {
    std::fprintf(stderr, "fb-record: %s\n", r.message().c_str());
    return r.code() == Errc::no_daemon || r.code() == Errc::version_mismatch ? 4 : 1;
  }
  for (auto &c : r->channels)
    if (c.dropped)
      std::fprintf(stderr, "fb-record: %s: dropped %llu\n", c.topic.c_str(),
                   (unsigned long long)c.dropped);
  std::fprintf(stderr,
               "fb-record: wrote %s: %llu messages on %zu channels in %.1f s, %llu bytes, "
               "dropped %llu (%s)\n",
               a.rec.out.c_str(), (unsigned long long)r->messages, r->channels.size(), r->seconds,
               (unsigned long long)r->bytes, (unsigned long long)r->dropped, r->ended.c_str());
  return r->ended == kEndedGone ? 4 : 0;
}

int run_info(const std::string &file) {
  auto i = info(file);
  if (!i) {
    std::fprintf(stderr, "fb-record: %s\n", i.message().c_str());
    return i.code() == Errc::not_found ? 2 : 1;
  }
  std::fputs(format_info(file, *i).c_str(), stdout);
  return 0;
}

// FILE.mcap -> FILE.recovered.mcap: a recovery never overwrites what it reads unless told (-o
// FILE), so a damaged original is kept for another try.
static std::string recovered_name(const std::string &in) {
  std::string stem =
      in.size() > 5 && in.substr(in.size() - 5) == ".mcap" ? in.substr(0, in.size() - 5) : in;
  return stem + ".recovered.mcap";
}

int run_recover(const std::string &in, const std::string &out_opt, bool force) {
  std::string out = out_opt.empty() ? recovered_name(in) : out_opt;
  struct stat st {};
  if (!force && out != in && ::stat(out.c_str(), &st) == 0) {
    std::fprintf(stderr, "fb-record: recover: %s exists (-f overwrites it, -o names another)\n",
                 printable(out).c_str());
    return 1;
  }
  auto end = mcap::recover(in, out, {});
  if (!end) {
    std::fprintf(stderr, "fb-record: %s\n", end.message().c_str());
    return end.code() == Errc::not_found ? 2 : 1;
  }
  for (auto &d : end->damaged)
    std::fprintf(stderr, "fb-record: dropped %s\n", printable(d).c_str());
  std::fprintf(stderr, "fb-record: recovered %llu of %llu bytes of %s into %s%s%s\n",
               (unsigned long long)end->valid, (unsigned long long)end->size, printable(in).c_str(),
               printable(out).c_str(),
               end->stopped.empty() ? "" : ": the rest: ", printable(end->stopped).c_str());
  return 0;
}

} // namespace fb::record::cli

// fb-record's command line over fb/record.hpp: options, and the three verbs (record, info,
// recover) as functions returning the exit status.
#pragma once

#include <CLI/CLI.hpp>
#include <atomic>
#include <string>

#include "fb/record.hpp"

namespace fb::record::cli {

struct Args {
  Options rec;
  std::string image = "jpeg", compression = "zstd";
  bool force = false;
  std::string file, recover_out;
  CLI::App *info = nullptr, *recover = nullptr;
};
void add_options(CLI::App &app, Args &a);
int run_record(Args &a, const std::atomic<bool> &stop);
int run_info(const std::string &file);
int run_recover(const std::string &in, const std::string &out, bool force);

} // namespace fb::record::cli

// fbctl load: a dump file applied all or nothing. The whole file is checked against the
// blackboard first (JSON shape, names, types, capacity, parameter and frequency ranges, links:
// existence, types, cycles and depth as they would be after the load); only then is anything
// changed, links first (undone if one is refused after all), values last.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "fb/blackboard.hpp"

namespace fb::cli {

struct LoadPlan {
  std::vector<std::pair<std::string, Value>> values; // in file order: params, then variables
  std::vector<std::string> declare;                  // names that do not exist yet, with types
  std::vector<Type> declare_types;
  std::vector<LinkInfo> links;
};

// Errors carry fbctl's codes: invalid_argument / type_mismatch (1), not_found (2), full (3).
Result<LoadPlan> plan_load(const Blackboard &bb, const nlohmann::json &j, const std::string &file);
// Applies a checked plan; on a refusal it undoes what it did and returns the refusal.
Status apply_load(Blackboard &bb, const LoadPlan &plan);

} // namespace fb::cli

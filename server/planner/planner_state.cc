#include "server/planner/planner_state.h"

#include <nlohmann/json.hpp>

namespace rad {
namespace pb = radiosity::v1;
namespace {

// The JSON meta of earlier servers: {"bake": {"files": [[name, sha256, size], ...]},
// "bake_cached_from": id, "trace_cursor": n, "gather_bakers": n, "outputs": [[...], ...]}.
bool FilesFromLegacyJson(const nlohmann::json& a,
                         google::protobuf::RepeatedPtrField<pb::OutputFile>* out) {
  if (!a.is_array()) return false;
  for (const nlohmann::json& e : a) {
    if (!e.is_array() || e.size() != 3 || !e[0].is_string() || !e[1].is_string() ||
        !e[2].is_number_integer())
      return false;
    pb::OutputFile* f = out->Add();
    f->set_name(e[0].get<std::string>());
    f->mutable_digest()->set_sha256(e[1].get<std::string>());
    f->mutable_digest()->set_size_bytes(e[2].get<int64_t>());
  }
  return true;
}

bool FromLegacyJson(const std::string& meta, pb::PlannerState* s) {
  const nlohmann::json j = nlohmann::json::parse(meta, nullptr, false);
  if (!j.is_object()) return false;
  if (j.contains("bake") && !FilesFromLegacyJson(j["bake"].value("files", nlohmann::json()),
                                                 s->mutable_bake()->mutable_files()))
    return false;
  if (j.contains("outputs") && !FilesFromLegacyJson(j["outputs"], s->mutable_outputs()))
    return false;
  if (j.contains("bake_cached_from") && j["bake_cached_from"].is_string())
    s->set_bake_cached_from(j["bake_cached_from"].get<std::string>());
  if (j.contains("trace_cursor") && j["trace_cursor"].is_number_integer())
    s->set_trace_cursor(j["trace_cursor"].get<int64_t>());
  if (j.contains("gather_bakers") && j["gather_bakers"].is_number_integer())
    s->set_gather_bakers(j["gather_bakers"].get<int32_t>());
  return true;
}

}  // namespace

absl::StatusOr<pb::PlannerState> ParsePlannerState(const std::string& meta) {
  pb::PlannerState s;
  if (meta.empty()) return s;
  if (meta[0] == '{' && FromLegacyJson(meta, &s)) return s;
  s.Clear();
  if (!s.ParseFromString(meta))
    return absl::DataLossError("the job's planner state does not parse");
  return s;
}

std::string SerializePlannerState(const pb::PlannerState& state) {
  return state.SerializeAsString();
}

}  // namespace rad

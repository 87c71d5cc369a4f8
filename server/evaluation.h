// The results of an evaluation job (DESIGN.md §12) per level of its sweep: the summary over seeds of the
// evaluation metrics, and the per-episode rows as CSV.
#pragma once

#include <nlohmann/json.hpp>
#include <span>
#include <string>

#include "server/spec.h"
#include "store/records.h"

namespace server {

// One summary per level of `spec` over the results recorded so far (results in idx order, as the store
// lists them): {"level", "field", "value", "condition", "seeds" (planned), "runs" (done),
// "distance_m": {"n", "mean", "sd", "se", "ci95_low", "ci95_high", "min", "q1", "median", "q3", "max"}
// (optim::Summarize; a figure that is not defined, e.g. sd of one run, is null), the means
// "rotation_rad_mean", "face_changes_mean", "airborne_fraction_mean", "energy_J_mean",
// "peak_tension_N_mean", "peak_motor_speed_m_s_mean", the maxima "peak_tension_N_max" and
// "peak_motor_speed_m_s_max", and "stable_fraction"} (the figures null while a level has no run). Pure.
nlohmann::json EvaluationLevelSummaries(const EvaluationSpec& spec,
                                        std::span<const store::EvaluationResult> results);

// The columns of EvaluationCsv, in order.
inline constexpr const char* kEvaluationCsvColumns[] = {"level",
                                                        "field",
                                                        "value",
                                                        "seed",
                                                        "distance_m",
                                                        "path_length_m",
                                                        "rotation_rad",
                                                        "face_changes",
                                                        "rod_axial_spin_rad_s",
                                                        "airborne_fraction",
                                                        "energy_J",
                                                        "peak_tension_N",
                                                        "peak_motor_speed_m_s",
                                                        "stretch_blocked_fraction",
                                                        "obstacles_touched",
                                                        "noise_rest_length_dev_rel",
                                                        "stable"};

// The results as CSV: a header of kEvaluationCsvColumns, then one row per level and seed (idx order);
// numbers in the shortest exact form, as the JSON has them; a plain evaluation's field and value empty.
std::string EvaluationCsv(const EvaluationSpec& spec, std::span<const store::EvaluationResult> results);

}  // namespace server

// The results of an evaluation job (DESIGN.md §12) per level of its sweep: the summary over seeds of the
// evaluation metrics, and the per-episode rows as CSV.
#pragma once

#include <nlohmann/json.hpp>
#include <span>
#include <string>

#include "jobs/spec.h"
#include "optim/stats.h"
#include "store/records.h"

namespace jobs {

// A figure each level summary gives of an evaluation key: its mean ("<key>_mean") or its largest value
// ("<key>_max"), with the description the OpenAPI document gives it.
struct LevelFigure {
  const char* key;
  const char* statistic;  // "mean" or "max"
  const char* description;
};
inline constexpr LevelFigure kLevelFigures[] = {
    {"heading_displacement_m", "mean", "mean displacement along the goal heading [m]"},
    {"target_progress_m", "mean", "mean progress toward the target [m]"},
    {"rotation_rad", "mean", "mean net rotation [rad]"},
    {"rotation_rate_rpm", "mean", "mean rotation rate [rpm]"},
    {"froude_number", "mean", "mean Froude number of the mean speed, v^2 / (g R)"},
    {"face_changes", "mean", "mean face changes"},
    {"airborne_fraction", "mean", "mean airborne fraction"},
    {"energy_J", "mean", "mean motor energy [J]"},
    {"peak_tension_N", "mean", "mean peak cable tension [N]"},
    {"peak_tension_N", "max", "largest peak cable tension [N]"},
    {"peak_motor_speed_m_s", "mean", "mean peak motor speed [m/s]"},
    {"peak_motor_speed_m_s", "max", "largest peak motor speed [m/s]"},
    {"stretch_blocked_fraction", "mean", "mean fraction of cable-steps the stretch limit blocked"},
    {"speed_capped_fraction", "mean", "mean fraction of cable-steps after the first second at the speed cap"},
    {"acceleration_capped_fraction", "mean",
     "mean fraction of cable-steps after the first second at the acceleration cap"},
};

// One summary per level of `spec` over the results recorded so far (results in idx order, as the store
// lists them): {"level", "field", "value", "condition", "seeds" (planned), "runs" (done),
// "distance_m": {"n", "mean", "sd", "se", "ci95_low", "ci95_high", "min", "q1", "median", "q3", "max"}
// (optim::Summarize; a figure that is not defined, e.g. sd of one run, is null), "fitness_m" the same of
// the task's fitness (a row without "fitness_m", stored before tasks existed, measured the distance),
// "<key>_<statistic>" for every kLevelFigures row, and "stable_fraction"} (the figures null while a level has
// no run, or when no run has the key: results stored before it was measured). Pure.
// A sample's summary as the API writes it (the SampleSummary schema): {"n", and each of
// optim::kSummaryFigures}, a figure that is not defined null.
nlohmann::json SummaryJson(const optim::SampleSummary& s);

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
                                                        "speed_capped_fraction",
                                                        "acceleration_capped_fraction",
                                                        "froude_number",
                                                        "rotation_rate_rpm",
                                                        "obstacles_touched",
                                                        "noise_rest_length_dev_rel",
                                                        "goal_heading_rad",
                                                        "heading_displacement_m",
                                                        "target_progress_m",
                                                        "fitness_m",
                                                        "stable"};

// The results as CSV: a header of kEvaluationCsvColumns, then one row per level and seed (idx order);
// numbers in the shortest exact form, as the JSON has them; a plain evaluation's field and value empty.
std::string EvaluationCsv(const EvaluationSpec& spec, std::span<const store::EvaluationResult> results);

}  // namespace jobs

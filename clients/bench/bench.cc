#include "bench.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <functional>
#include <iostream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "bare_bullet.h"
#include "optim/evaluator.h"
#include "optim_overhead.h"
#include "sim/evaluate.h"
#include "sim/rng.h"
#include "sim/world.h"

namespace bench {
namespace {

double Seconds(const std::function<void()>& work) {
  const auto start = std::chrono::steady_clock::now();
  work();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Median of `repeats` timings: robust to a single disturbed run on a shared machine.
double MedianSeconds(int repeats, const std::function<void()>& work) {
  std::vector<double> times;
  for (int i = 0; i < repeats; ++i) times.push_back(Seconds(work));
  std::sort(times.begin(), times.end());
  return times[times.size() / 2];
}

sim::Policy RandomPolicy(uint64_t seed, const sim::RobotSpec& robot) {
  sim::internal::Rng rng(seed);
  std::vector<double> genome(sim::kGenomeSize);
  for (double& g : genome) g = rng.Uniform();
  return sim::GenomeToPolicy(genome, robot);
}

// Evaluates `genomes` as one batch on a pool of `threads` workers: the evaluator the optimisers use.
double BatchSeconds(const std::vector<optim::Genome>& genomes, int threads, const sim::RobotSpec& robot,
                    const sim::Episode& episode, sim::SettledCache* cache) {
  optim::ThreadPool pool(threads);
  const optim::Objective objective = [&](std::span<const double> genome, uint64_t seed) {
    return sim::Evaluate(robot, {}, episode, sim::GenomeToPolicy(genome, robot), seed, cache).distance_m;
  };
  return Seconds([&] { (void)optim::EvaluateBatch(pool, objective, genomes, 1, 0, optim::ObjectiveSpec{}); });
}

// Runs the bare Bullet rollout of each policy on `threads` plain threads: the scaling the machine itself
// allows for this work, as a baseline for the evaluator's.
double BareBatchSeconds(const std::vector<sim::Policy>& policies, int threads, const sim::RobotSpec& robot,
                        const sim::Episode& episode) {
  return Seconds([&] {
    std::atomic<size_t> next{0};
    std::vector<std::thread> workers;
    for (int t = 0; t < threads; ++t) {
      workers.emplace_back([&] {
        for (size_t i; (i = next++) < policies.size();) BareBulletRollout(robot, episode, policies[i]);
      });
    }
    for (auto& w : workers) w.join();
  });
}

// Process CPU time, to tell a saturated machine from poor scaling.
double CpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

}  // namespace

int RunBench(const BenchOptions& options) {
  const bool quick = options.quick;
  const int threads = std::max(1, options.threads);
  const sim::RobotSpec robot;
  sim::Episode episode;  // 5 s + 60 s at 1 ms
  if (quick) episode.duration_s = 10;
  const int repeats = quick ? 1 : 3;
  const sim::Policy policy = RandomPolicy(1, robot);
  const long steps = std::lround((episode.settle_s + episode.duration_s) / episode.dt_s);

  std::fprintf(stderr, "bench: one evaluation vs a bare Bullet loop (%ld steps, median of %d)\n", steps,
               repeats);
  const double eval_s =
      MedianSeconds(repeats, [&] { sim::Evaluate(robot, {}, episode, policy, 1, nullptr); });
  const double bare_s = MedianSeconds(repeats, [&] { BareBulletRollout(robot, episode, policy); });

  // The default obstacle field (one layout) under a rolling gait, which meets and leaves obstacles, against
  // the same gait on open ground; and, as the before figure, the field through Bullet's own compound
  // algorithm, which the field's algorithm equals bit for bit (sim/field_collision.h).
  std::fprintf(stderr, "bench: a rolling gait on open ground and in the obstacle field\n");
  const sim::Policy rolling = sim::HandcodedPolicy(robot, 4.0, 0.0);
  sim::Condition field;
  field.obstacles = sim::Obstacles{};
  field.obstacles->layout_seed = 1;
  const double open_s =
      MedianSeconds(repeats, [&] { sim::Evaluate(robot, {}, episode, rolling, 1, nullptr); });
  // The gait's median seconds under `condition` through our collision algorithms (its evaluation kept in
  // `kept`), and through Bullet's own.
  const auto ours_and_bullets = [&](const sim::Condition& condition, sim::Evaluation& kept) {
    const double ours_s =
        MedianSeconds(repeats, [&] { kept = sim::Evaluate(robot, condition, episode, rolling, 1, nullptr); });
    const sim::internal::ScopedFieldCollision bullet(sim::internal::FieldCollision::kBulletCompound);
    const double bullet_s =
        MedianSeconds(repeats, [&] { sim::Evaluate(robot, condition, episode, rolling, 1, nullptr); });
    return std::pair{ours_s, bullet_s};
  };
  sim::Evaluation in_field;
  const auto [field_s, bullet_field_s] = ours_and_bullets(field, in_field);

  // The default terrain (one draw) under the same gait, against open ground; and, as the before figure,
  // through Bullet's own convex-concave algorithm, which the terrain's algorithm equals bit for bit
  // (sim/terrain_collision.h).
  std::fprintf(stderr, "bench: a rolling gait on the default terrain\n");
  sim::Condition rough;
  rough.terrain = sim::Terrain{};
  rough.terrain->layout_seed = 1;
  sim::Evaluation on_terrain;
  const auto [terrain_s, bullet_terrain_s] = ours_and_bullets(rough, on_terrain);

  std::fprintf(stderr, "bench: settled-state reuse\n");
  sim::SettledCache cache;
  sim::Evaluate(robot, {}, episode, policy, 1, &cache);  // warm the cache
  const double cached_s =
      MedianSeconds(repeats, [&] { sim::Evaluate(robot, {}, episode, policy, 1, &cache); });

  std::fprintf(stderr, "bench: batch of 8 evaluations on 1 and %d threads\n", threads);
  std::vector<optim::Genome> batch;
  std::vector<sim::Policy> bare_batch;
  for (int i = 0; i < 8; ++i) {
    bare_batch.push_back(
        sim::GenomeToPolicy(sim::PolicyToGenome(RandomPolicy(100 + i, robot), robot), robot));
    batch.push_back(sim::PolicyToGenome(bare_batch.back(), robot));
  }
  // Alternate 1-thread and n-thread runs and keep the fastest of each: the least disturbed by whatever
  // else the machine runs. CPU seconds tell a saturated machine from poor scaling.
  double one_s = 1e300, many_s = 1e300, one_cpu_s = 0, many_cpu_s = 0, bare_one_s = 1e300,
         bare_many_s = 1e300;
  for (int r = 0; r < repeats; ++r) {
    const double cpu0 = CpuSeconds();
    const double t1 = BatchSeconds(batch, 1, robot, episode, &cache);
    const double cpu1 = CpuSeconds();
    const double tn = BatchSeconds(batch, threads, robot, episode, &cache);
    const double cpu2 = CpuSeconds();
    if (t1 < one_s) one_s = t1, one_cpu_s = cpu1 - cpu0;
    if (tn < many_s) many_s = tn, many_cpu_s = cpu2 - cpu1;
    bare_one_s = std::min(bare_one_s, BareBatchSeconds(bare_batch, 1, robot, episode));
    bare_many_s = std::min(bare_many_s, BareBatchSeconds(bare_batch, threads, robot, episode));
  }

  std::fprintf(stderr, "bench: optimiser overhead per generation\n");
  const nlohmann::json overhead = tensegrity::bench::MeasureOptimizerOverhead(eval_s, quick ? 3 : 10);

  nlohmann::json out = {
      {"episode", sim::ToJson(episode)},
      {"hardware_threads", std::thread::hardware_concurrency()},
      {"evaluation",
       {{"seconds_per_evaluation", eval_s},
        {"bare_bullet_seconds", bare_s},
        {"ratio_to_bare_bullet", eval_s / bare_s},
        {"target_ratio_max", 1.15},
        {"microseconds_per_step", 1e6 * eval_s / steps}}},
      {"obstacles",
       {{"obstacle_count",
         sim::ObstacleCount(*field.obstacles,
                            sim::ObstacleExtent_m(*field.obstacles, robot.rod_length_m, episode))},
        {"obstacles_touched", in_field.obstacles_touched},
        {"distance_m", in_field.distance_m},
        {"seconds_open_ground", open_s},
        {"seconds_in_field", field_s},
        {"ratio_to_open_ground", field_s / open_s},
        {"target_ratio_max", 1.15},
        {"seconds_in_field_bullet_compound", bullet_field_s},
        {"bullet_compound_ratio_to_open_ground", bullet_field_s / open_s}}},
      {"terrain",
       {{"samples_per_side",
         sim::TerrainSamplesPerSide(
             *rough.terrain, sim::TerrainExtent_m(*rough.terrain, robot.rod_length_m, episode.duration_s))},
        {"distance_m", on_terrain.distance_m},
        {"seconds_open_ground", open_s},
        {"seconds_on_terrain", terrain_s},
        {"ratio_to_open_ground", terrain_s / open_s},
        {"seconds_on_terrain_bullet_convex_concave", bullet_terrain_s},
        {"bullet_convex_concave_ratio_to_open_ground", bullet_terrain_s / open_s}}},
      {"settled_state_reuse",
       {{"seconds_without_cache", eval_s},
        {"seconds_with_cache", cached_s},
        {"saving_fraction", 1.0 - cached_s / eval_s},
        {"settle_fraction_of_steps", episode.settle_s / (episode.settle_s + episode.duration_s)}}},
      {"batch_of_8",
       {{"threads", threads},
        {"seconds_1_thread", one_s},
        {"seconds_n_threads", many_s},
        {"speedup", one_s / many_s},
        {"cpu_seconds_1_thread", one_cpu_s},
        {"cpu_seconds_n_threads", many_cpu_s},
        {"repeats_fastest_of", repeats},
        {"bare_bullet_speedup", bare_one_s / bare_many_s},
        {"target_speedup_min", 1.8}}},
      {"optimizer_overhead", overhead},
  };
  std::cout << out.dump(2) << std::endl;
  return 0;
}

}  // namespace bench

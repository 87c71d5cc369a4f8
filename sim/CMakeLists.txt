add_library(tensegrity_sim STATIC
  robot.cc
  condition.cc
  policy.cc
  placement.cc
  world.cc
  field_collision.cc
  evaluate.cc
  goal.cc
)
tensegrity_headers(tensegrity_sim
  PUBLIC
    condition.h
    error.h
    evaluate.h
    field_effect.h
    goal.h
    policy.h
    robot.h
    sensors.h
  INTERNAL
    cable_law.h
    field_collision.h
    placement.h
    rng.h
    world.h
)
target_link_libraries(tensegrity_sim PUBLIC tensegrity_base PkgConfig::BULLET nlohmann_json::nlohmann_json Threads::Threads)

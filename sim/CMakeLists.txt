add_library(tensegrity_sim STATIC
  robot.cc
  condition.cc
  policy.cc
  placement.cc
  world.cc
  evaluate.cc
)
target_include_directories(tensegrity_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tensegrity_sim PUBLIC tensegrity_base PkgConfig::BULLET nlohmann_json::nlohmann_json Threads::Threads)

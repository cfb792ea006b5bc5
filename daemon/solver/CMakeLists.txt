add_library(calib_solver STATIC src/placeholder.cpp)
target_include_directories(calib_solver PUBLIC include)
target_link_libraries(calib_solver PUBLIC calib_proto Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE Ceres::ceres)
calib_target_defaults(calib_solver)

# SPDX-License-Identifier: MIT
# Solver benchmarks: efficiency study (accuracy vs the Cramér–Rao bound), solve times, and
# results on the real recordings next to their reference numbers.
add_executable(bench_efficiency bench_efficiency.cpp)
target_link_libraries(bench_efficiency PRIVATE calib_solver_sim)
calib_target_defaults(bench_efficiency)

add_executable(bench_solve_time bench_solve_time.cpp)
target_link_libraries(bench_solve_time PRIVATE calib_solver_sim calib_solver_io benchmark::benchmark)
target_compile_definitions(bench_solve_time PRIVATE CALIB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
calib_target_defaults(bench_solve_time)

add_executable(bench_real bench_real.cpp)
target_link_libraries(bench_real PRIVATE calib_solver calib_solver_io)
target_compile_definitions(bench_real PRIVATE CALIB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
calib_target_defaults(bench_real)

add_executable(bench_offline_pipeline bench_offline_pipeline.cpp)
target_link_libraries(bench_offline_pipeline PRIVATE calib_solver calib_solver_io)
target_compile_definitions(bench_offline_pipeline PRIVATE CALIB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CALIB_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(bench_offline_pipeline calibctl)
calib_target_defaults(bench_offline_pipeline)

add_executable(bench_floor bench_floor.cpp)
target_link_libraries(bench_floor PRIVATE calib_solver_sim)
calib_target_defaults(bench_floor)

add_executable(bench_pipeline_efficiency bench_pipeline_efficiency.cpp)
target_link_libraries(bench_pipeline_efficiency PRIVATE calib_solver_sim)
calib_target_defaults(bench_pipeline_efficiency)

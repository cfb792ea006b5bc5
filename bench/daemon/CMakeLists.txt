# SPDX-License-Identifier: MIT
# Benchmarks of calibd's session path (samples/s through the detector and the FSM).
add_executable(bench_session bench_session.cpp)
target_link_libraries(bench_session PRIVATE calib_core benchmark::benchmark)
calib_target_defaults(bench_session)

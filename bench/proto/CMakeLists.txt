# SPDX-License-Identifier: MIT
# Wire codec benchmarks: decoder throughput beside memcpy (issue 5 item 5).
add_executable(bench_decoder bench_decoder.cpp)
target_link_libraries(bench_decoder PRIVATE calib_proto benchmark::benchmark)
calib_target_defaults(bench_decoder)

# SPDX-License-Identifier: MIT
# Driver benchmarks: end-to-end ingest of mock devices over ptys.
add_executable(bench_ingest bench_ingest.cpp)
target_link_libraries(bench_ingest PRIVATE calib_drivers nlohmann_json::nlohmann_json)
calib_target_defaults(bench_ingest)
if(TARGET mock_device)
  add_dependencies(bench_ingest mock_device)
  target_compile_definitions(bench_ingest PRIVATE CALIB_MOCK_DEVICE="$<TARGET_FILE:mock_device>")
endif()

# SPDX-License-Identifier: MIT

# calib_ceres: Ceres with what it pulls in linked statically. Debian's Ceres is an archive
# (libceres.a), but its imported target links glog, gflags, SuiteSparse, CXSparse and
# BLAS/LAPACK/ATLAS as shared objects: with their own dependencies (gfortran, quadmath, gomp,
# unwind, lzma, metis, ...) 25 libraries that every process linking the solver maps, relocates
# and initialises before main(), more time than `calibctl solve` spends parsing, detecting and
# solving the Xsens recording (docs/solver.md, "Speed"). The fits use DENSE_QR on Eigen, so the
# sparse and LAPACK code Ceres references is linked but never runs; only the archive members it
# references are copied in. Two stay shared: METIS has no archive in Debian, and libunwind's
# archive (glog's stack traces) is not position-independent; libmetis needs only libc and libm,
# libunwind liblzma. The compile side (include directories, glog/gflags definitions) is the
# imported targets' own.
set(CALIB_CERES_ARCHIVES glog gflags spqr cholmod amd camd ccolamd colamd suitesparseconfig cxsparse
  lapack f77blas cblas atlas)
set(calib_ceres_link "$<TARGET_FILE:Ceres::ceres>")
foreach(name IN LISTS CALIB_CERES_ARCHIVES)
  find_library(CALIB_ARCHIVE_${name} NAMES lib${name}.a REQUIRED)
  list(APPEND calib_ceres_link ${CALIB_ARCHIVE_${name}})
endforeach()
find_library(CALIB_UNWIND NAMES unwind libunwind.so.8 REQUIRED)
find_library(CALIB_METIS NAMES metis libmetis.so.5 REQUIRED)
add_library(calib_ceres INTERFACE)
foreach(dep Ceres::ceres glog::glog gflags)
  get_target_property(defs ${dep} INTERFACE_COMPILE_DEFINITIONS)
  get_target_property(incs ${dep} INTERFACE_INCLUDE_DIRECTORIES)
  if(defs)
    target_compile_definitions(calib_ceres INTERFACE ${defs})
  endif()
  if(incs)
    target_include_directories(calib_ceres SYSTEM INTERFACE ${incs})
  endif()
endforeach()
# libunwind also exports the _Unwind_* functions of C++ exception handling: libgcc_s is named
# first, so the loader finds GCC's (as it did when glog brought libunwind in). The Fortran
# runtime of LAPACK/BLAS and the OpenMP runtime of CHOLMOD come from the compiler's own directory.
target_link_libraries(calib_ceres INTERFACE ${calib_ceres_link} -lgcc_s ${CALIB_UNWIND} ${CALIB_METIS}
  -l:libgfortran.a -l:libquadmath.a -l:libgomp.a Eigen3::Eigen Threads::Threads m)

# calib_solver: models, methods, uncertainty, acceptance, static detection (no I/O).
add_library(calib_solver STATIC
  src/names.cpp
  src/model.cpp
  src/gravity.cpp
  src/crlb.cpp
  src/fit_common.cpp
  src/fit_closed_form.cpp
  src/fit_ceres.cpp
  src/validate.cpp
  src/uncertainty.cpp
  src/error_floor.cpp
  src/predicted_error.cpp
  src/model_advice.cpp
  src/acceptance.cpp
  src/dispatch.cpp
  src/lopo.cpp
  src/solve.cpp
  src/result_json.cpp
  src/static_detector.cpp
  src/sample_array.cpp
  src/verify.cpp)
target_include_directories(calib_solver PUBLIC include)
target_link_libraries(calib_solver PUBLIC calib_common Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE calib_ceres fmt::fmt)
calib_target_defaults(calib_solver)

# calib_solver_io: file input for the offline tools (kept out of the pure solver).
add_library(calib_solver_io STATIC io/src/csv_recording.cpp io/src/csv_header.cpp)
target_include_directories(calib_solver_io PUBLIC io/include)
target_link_libraries(calib_solver_io PUBLIC calib_solver PRIVATE fmt::fmt)
calib_target_defaults(calib_solver_io)

# calib_solver_sim: simulated poses with known truth (tests, efficiency study).
add_library(calib_solver_sim STATIC sim/src/simulate.cpp sim/src/efficiency.cpp sim/src/pipeline_efficiency.cpp)
target_include_directories(calib_solver_sim PUBLIC sim/include)
target_link_libraries(calib_solver_sim PUBLIC calib_solver)
calib_target_defaults(calib_solver_sim)

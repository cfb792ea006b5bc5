// SPDX-License-Identifier: MIT
// Contract: calibctl starts lean (issue 10, lean offline path). Every shared library a process
// loads costs mappings, relocations and page faults before main() runs; on this machine class
// the 25 libraries Ceres used to pull in (glog, gflags, SuiteSparse, BLAS/LAPACK/ATLAS,
// gfortran, ...) cost more than parsing, detecting and solving the Xsens recording together.
// calibctl links those statically (docs/solver.md, "Speed"), so its dynamic section may name
// only the C and C++ runtime, fmt, and the two the Ceres stack cannot link statically on
// Debian 12: libmetis (no archive) and libunwind (its archive is not position-independent).
// The check reads the ELF file itself (no readelf needed).
#include <elf.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "test_paths.hpp"

namespace {

// DT_NEEDED entries of a 64-bit ELF file, from its .dynamic section and the string table that
// section links to. Empty when the file is not a dynamically linked ELF64 object.
std::vector<std::string> needed_libraries(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  std::vector<char> file(in ? static_cast<std::size_t>(in.tellg()) : 0);
  in.seekg(0);
  in.read(file.data(), static_cast<std::streamsize>(file.size()));
  std::vector<std::string> out;
  if (file.size() < sizeof(Elf64_Ehdr) || std::memcmp(file.data(), ELFMAG, SELFMAG) != 0 ||
      file[EI_CLASS] != ELFCLASS64)
    return out;
  Elf64_Ehdr eh;
  std::memcpy(&eh, file.data(), sizeof eh);
  auto section = [&](std::size_t i) {
    Elf64_Shdr sh{};
    const std::size_t off = eh.e_shoff + i * eh.e_shentsize;
    if (off + sizeof sh <= file.size()) std::memcpy(&sh, file.data() + off, sizeof sh);
    return sh;
  };
  for (std::size_t i = 0; i < eh.e_shnum; ++i) {
    const Elf64_Shdr dyn = section(i);
    if (dyn.sh_type != SHT_DYNAMIC) continue;
    const Elf64_Shdr str = section(dyn.sh_link);
    for (std::size_t off = dyn.sh_offset;
         off + sizeof(Elf64_Dyn) <= dyn.sh_offset + dyn.sh_size && off + sizeof(Elf64_Dyn) <= file.size();
         off += sizeof(Elf64_Dyn)) {
      Elf64_Dyn d;
      std::memcpy(&d, file.data() + off, sizeof d);
      if (d.d_tag == DT_NULL) break;
      if (d.d_tag != DT_NEEDED || str.sh_offset + d.d_un.d_val >= file.size()) continue;
      out.emplace_back(file.data() + str.sh_offset + d.d_un.d_val);
    }
  }
  return out;
}

// "libfmt.so.9" -> "libfmt"
std::string stem(const std::string& soname) {
  return soname.substr(0, soname.find(".so"));
}

TEST(CalibctlStartup, LoadsOnlyTheRuntimeFmtMetisAndUnwind) {
  const std::string calibctl = calib::test::binary_dir() + "/tools/calibctl";
  const std::vector<std::string> needed = needed_libraries(calibctl);
  // The parser must see the C library at least, or an empty list would pass for any binary.
  ASSERT_TRUE(std::any_of(needed.begin(), needed.end(), [](const std::string& s) { return stem(s) == "libc"; }))
      << calibctl << " has no readable DT_NEEDED entries";
  const std::set<std::string> allowed = {"libc",   "libm",     "libstdc++", "libgcc_s",
                                         "libfmt", "libmetis", "libunwind", "ld-linux-x86-64"};
  std::string extra;
  for (const auto& lib : needed)
    if (!allowed.contains(stem(lib))) extra += " " + lib;
  EXPECT_TRUE(extra.empty()) << "calibctl loads libraries beyond the runtime, fmt, metis and unwind:" << extra;
}

}  // namespace

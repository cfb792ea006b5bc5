// SPDX-License-Identifier: MIT
// The state directory and the one-daemon-per-database lock (see store_lock.hpp).
#include "calib/store/store_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <vector>

#include "calib/errno_text.hpp"

namespace calib::store {

Result<void> prepare_directory(const std::string& db_path) {
  const auto dir = std::filesystem::path(db_path).parent_path();
  if (dir.empty()) return {};
  // The missing ancestors, outermost first.
  std::vector<std::filesystem::path> missing;
  for (auto p = dir; !p.empty() && p != p.root_path(); p = p.parent_path()) {
    struct stat st {};
    if (::stat(p.c_str(), &st) == 0) break;
    missing.push_back(p);
  }
  for (auto it = missing.rbegin(); it != missing.rend(); ++it) {
    if (::mkdir(it->c_str(), 0750) != 0 && errno != EEXIST) {
      return fail(ErrorCode::kIo, "create directory " + it->string() + ": " + calib::errno_message(errno));
    }
    (void)::chmod(it->c_str(), 0750);  // exactly 0750 whatever the umask
  }
  return {};
}

Result<StoreLock> StoreLock::acquire(const std::string& db_path) {
  const std::string path = db_path + ".lock";
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0640);
  if (fd < 0) return fail(ErrorCode::kIo, "lock " + path + ": " + calib::errno_message(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char pid[32] = {};
    const ssize_t n = ::pread(fd, pid, sizeof pid - 1, 0);
    ::close(fd);
    if (err == EWOULDBLOCK) {
      std::string holder = n > 0 ? std::string(pid, static_cast<std::size_t>(n)) : std::string();
      while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
      return fail(ErrorCode::kBusy, "the database " + db_path + " is in use by another calibd" +
                                        (holder.empty() ? std::string() : " (pid " + holder + ")") +
                                        "; one daemon per database (lock " + path + ")");
    }
    return fail(ErrorCode::kIo, "lock " + path + ": " + calib::errno_message(err));
  }
  const std::string text = std::to_string(::getpid()) + "\n";
  // The pid only names the holder in another daemon's refusal; the lock holds without it.
  [[maybe_unused]] const bool named =
      ::ftruncate(fd, 0) == 0 && ::pwrite(fd, text.data(), text.size(), 0) == static_cast<ssize_t>(text.size());
  return StoreLock(fd);
}

StoreLock::~StoreLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace calib::store

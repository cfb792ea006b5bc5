// SPDX-License-Identifier: MIT
// The one rule for calibd's default varlink socket, shared by the daemon (where it binds
// without --socket) and every client (where it connects without --socket), so the two agree
// for every kind of user:
//   root                      /run/calibd/calibd.sock
//   a user, XDG_RUNTIME_DIR   $XDG_RUNTIME_DIR/calibd/calibd.sock
//   a user without it         /tmp/calibd-UID/calibd.sock
// A client tries the socket of its own kind of user first and then the system daemon's
// (/run/calibd/calibd.sock: an operator who is not root talks to the system service).
#pragma once

#include <string>
#include <vector>

namespace calib {

inline constexpr const char* kSystemSocketPath = "/run/calibd/calibd.sock";

// Where calibd binds by default (for this process's effective uid and environment).
std::string daemon_default_socket_path();

// Where a client looks, in order: daemon_default_socket_path(), then the system socket.
std::vector<std::string> client_socket_candidates();

// The first candidate that exists as a socket; the first candidate when none does (so the
// error names where a daemon of this user would be).
std::string client_default_socket_path();

}  // namespace calib

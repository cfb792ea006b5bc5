// SPDX-License-Identifier: MIT
// Who a peer of the control socket is, in calibd's terms (docs/access.md): one of three roles,
// decided once per connection from the peer's SO_PEERCRED uid and gid and the groups of that
// uid (getpwuid_r + getgrouplist, so a user added to a group is one at the next connect).
//
//   admin     root (when root_is_admin), a uid of admin_uids (calibd adds its own), or a
//             member of the admin group; may do everything an operator may, and write flash
//   operator  a member of the operator group (every admin is one too); lists devices, runs
//             sessions, reads results
//   none      anyone else who can open the socket; only the org.varlink.service introspection
//
// decide_role() is pure (unit-tested); resolve_peer() and group_id() do the NSS look-ups.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace calib::control {

enum class Role : std::uint8_t { kNone, kOperator, kAdmin };  // ordered: each includes the one before

const char* role_name(Role role);  // "none", "operator", "admin"

// The rule, with the groups resolved to ids (a configured group that does not exist is nullopt:
// nobody is a member).
struct AccessRules {
  bool root_is_admin = true;
  std::vector<uid_t> admin_uids;
  std::optional<gid_t> admin_gid;
  std::optional<gid_t> operator_gid;
  // No operator group configured: every peer that can open the socket is an operator (the
  // socket's mode and group are then the only gate).
  bool everyone_is_operator = false;
};

Role decide_role(const AccessRules& rules, uid_t uid, std::span<const gid_t> groups);

struct PeerIdentity {
  std::string user;           // the passwd name; empty for a uid without an entry
  std::vector<gid_t> groups;  // the SO_PEERCRED gid, the passwd gid and every group of the user
};

PeerIdentity resolve_peer(uid_t uid, gid_t gid);
std::optional<gid_t> group_id(const std::string& name);
// "uid 1001 (alice)", or "uid 47101" without a passwd entry.
std::string describe_uid(uid_t uid);

}  // namespace calib::control

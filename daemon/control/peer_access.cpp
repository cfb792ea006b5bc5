// SPDX-License-Identifier: MIT
// The role rule and the peer look-ups of the control socket (see peer_access.hpp).
#include "peer_access.hpp"

#include <grp.h>
#include <pwd.h>

#include <algorithm>

namespace calib::control {
namespace {

constexpr std::size_t kNssBuffer = 16384;

bool contains(std::span<const gid_t> groups, std::optional<gid_t> gid) {
  return gid && std::find(groups.begin(), groups.end(), *gid) != groups.end();
}

std::optional<passwd> lookup_user(uid_t uid, std::vector<char>& buf) {
  passwd pw{};
  passwd* found = nullptr;
  if (::getpwuid_r(uid, &pw, buf.data(), buf.size(), &found) != 0 || found == nullptr) return std::nullopt;
  return pw;
}

}  // namespace

const char* role_name(Role role) {
  switch (role) {
    case Role::kAdmin:
      return "admin";
    case Role::kOperator:
      return "operator";
    case Role::kNone:
      break;
  }
  return "none";
}

Role decide_role(const AccessRules& rules, uid_t uid, std::span<const gid_t> groups) {
  if (uid == 0 && rules.root_is_admin) return Role::kAdmin;
  if (std::find(rules.admin_uids.begin(), rules.admin_uids.end(), uid) != rules.admin_uids.end()) {
    return Role::kAdmin;
  }
  if (contains(groups, rules.admin_gid)) return Role::kAdmin;
  if (rules.everyone_is_operator || contains(groups, rules.operator_gid)) return Role::kOperator;
  return Role::kNone;
}

PeerIdentity resolve_peer(uid_t uid, gid_t gid) {
  PeerIdentity out;
  out.groups.push_back(gid);
  std::vector<char> buf(kNssBuffer);
  auto pw = lookup_user(uid, buf);
  if (!pw) return out;
  out.user = pw->pw_name;
  int count = 64;
  std::vector<gid_t> groups(static_cast<std::size_t>(count));
  if (::getgrouplist(pw->pw_name, pw->pw_gid, groups.data(), &count) < 0) {
    // `count` now holds the number needed.
    groups.resize(static_cast<std::size_t>(count));
    if (::getgrouplist(pw->pw_name, pw->pw_gid, groups.data(), &count) < 0) count = 0;
  }
  groups.resize(static_cast<std::size_t>(count));
  out.groups.insert(out.groups.end(), groups.begin(), groups.end());
  out.groups.push_back(pw->pw_gid);
  return out;
}

std::optional<gid_t> group_id(const std::string& name) {
  std::vector<char> buf(kNssBuffer);
  group gr{};
  group* found = nullptr;
  if (::getgrnam_r(name.c_str(), &gr, buf.data(), buf.size(), &found) != 0 || found == nullptr) return std::nullopt;
  return found->gr_gid;
}

std::string describe_uid(uid_t uid) {
  std::vector<char> buf(kNssBuffer);
  auto pw = lookup_user(uid, buf);
  std::string out = "uid " + std::to_string(uid);
  if (pw) out += std::string(" (") + pw->pw_name + ")";
  return out;
}

}  // namespace calib::control

// SPDX-License-Identifier: MIT
// The role rule of the control socket (daemon/control/peer_access.hpp, docs/access.md): who
// is an admin, who an operator, who neither, from a uid and its groups.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <string>
#include <vector>

#include "peer_access.hpp"

namespace calib::control {
namespace {

constexpr gid_t kAdmins = 2001;
constexpr gid_t kOperators = 2002;
constexpr gid_t kOther = 2003;

AccessRules lab_rules() {
  AccessRules r;
  r.admin_uids = {990};  // the daemon's own user
  r.admin_gid = kAdmins;
  r.operator_gid = kOperators;
  return r;
}

TEST(PeerRole, RootTheDaemonsUidAndAdminGroupMembersAreAdmins) {
  const auto rules = lab_rules();
  EXPECT_EQ(decide_role(rules, 0, std::vector<gid_t>{}), Role::kAdmin);
  EXPECT_EQ(decide_role(rules, 990, std::vector<gid_t>{kOther}), Role::kAdmin);
  EXPECT_EQ(decide_role(rules, 1001, std::vector<gid_t>{kOther, kAdmins}), Role::kAdmin);
  // In both groups: the higher role.
  EXPECT_EQ(decide_role(rules, 1001, std::vector<gid_t>{kOperators, kAdmins}), Role::kAdmin);
}

TEST(PeerRole, OperatorGroupMembersAreOperatorsEveryoneElseHasNoRole) {
  const auto rules = lab_rules();
  EXPECT_EQ(decide_role(rules, 1002, std::vector<gid_t>{kOther, kOperators}), Role::kOperator);
  EXPECT_EQ(decide_role(rules, 1003, std::vector<gid_t>{kOther}), Role::kNone);
  EXPECT_EQ(decide_role(rules, 1003, std::vector<gid_t>{}), Role::kNone);
}

TEST(PeerRole, RootIsAdminOnlyWhileRootIsAdmin) {
  auto rules = lab_rules();
  rules.root_is_admin = false;
  EXPECT_EQ(decide_role(rules, 0, std::vector<gid_t>{}), Role::kNone);
  EXPECT_EQ(decide_role(rules, 0, std::vector<gid_t>{kOperators}), Role::kOperator);
}

TEST(PeerRole, AGroupThatDoesNotExistMakesNobodyAMember) {
  AccessRules rules;  // both groups configured but missing: resolved to nullopt
  EXPECT_EQ(decide_role(rules, 1002, std::vector<gid_t>{kOperators, kAdmins}), Role::kNone);
}

TEST(PeerRole, WithoutAnOperatorGroupEveryPeerIsAnOperator) {
  AccessRules rules;
  rules.everyone_is_operator = true;
  EXPECT_EQ(decide_role(rules, 1003, std::vector<gid_t>{}), Role::kOperator);
  rules.admin_gid = kAdmins;
  EXPECT_EQ(decide_role(rules, 1003, std::vector<gid_t>{kAdmins}), Role::kAdmin);
}

TEST(PeerRole, RolesAreOrderedAndNamed) {
  EXPECT_LT(Role::kNone, Role::kOperator);
  EXPECT_LT(Role::kOperator, Role::kAdmin);
  EXPECT_STREQ(role_name(Role::kNone), "none");
  EXPECT_STREQ(role_name(Role::kOperator), "operator");
  EXPECT_STREQ(role_name(Role::kAdmin), "admin");
}

TEST(PeerIdentity, ThePeerCredentialsGidAlwaysCountsAndAUidWithoutAnEntryHasNoName) {
  // A uid no passwd file has (setuid needs no entry): only the SO_PEERCRED gid.
  const auto stranger = resolve_peer(4242424, 4242);
  EXPECT_TRUE(stranger.user.empty());
  EXPECT_EQ(stranger.groups, std::vector<gid_t>{4242});
  EXPECT_EQ(describe_uid(4242424), "uid 4242424");
  // This process's own user: its name and its primary group.
  const auto self = resolve_peer(::getuid(), ::getgid());
  if (!self.user.empty()) {
    EXPECT_NE(std::find(self.groups.begin(), self.groups.end(), ::getgid()), self.groups.end());
    EXPECT_EQ(describe_uid(::getuid()), "uid " + std::to_string(::getuid()) + " (" + self.user + ")");
  }
  EXPECT_FALSE(group_id("calibd-no-such-group-for-tests"));
}

}  // namespace
}  // namespace calib::control

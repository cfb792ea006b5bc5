// SPDX-License-Identifier: MIT
// io.calibd session methods: StartSession (and CheckSession, its checks alone), Subscribe, ConfirmPose, SkipPose,
// RedoPose, Abort, GetResult, ListSessions, Export. Live sessions come from the registry; finished ones of earlier runs
// from the store. Controlling a session (ConfirmPose, SkipPose, RedoPose, Abort) needs its owner's uid or an admin;
// reading (Subscribe, GetResult, ListSessions, Export) is open to every peer that may connect.
#pragma once

#include <memory>
#include <optional>

#include "flash_methods.hpp"
#include "service_context.hpp"
#include "session_registry.hpp"

namespace calib::service {

class SessionMethods {
 public:
  SessionMethods(ServiceContext& ctx, SessionRegistry& sessions, const FlashMethods& flash)
      : ctx_(ctx), sessions_(sessions), flash_(flash) {}

  void register_methods(control::VarlinkServer& server);

 private:
  // A StartSession/CheckSession request that passed every check of session_start_checks.hpp.
  struct StartRequest {
    session::SessionOptions options;
    std::vector<session::SlotSpec> slots;
    std::vector<std::shared_ptr<drivers::Device>> devices;
    std::vector<std::string> warnings;
  };
  // Decodes and checks a StartSession/CheckSession request; on a refusal it has replied with
  // the typed error and returns nullopt.
  std::optional<StartRequest> checked_start(const VarlinkCall& call, const ReplyPtr& reply) const;
  void start_session(const VarlinkCall& call, ReplyPtr reply);
  void check_session(const VarlinkCall& call, ReplyPtr reply);
  void subscribe(const VarlinkCall& call, ReplyPtr reply);
  void confirm_pose(const VarlinkCall& call, ReplyPtr reply);
  void skip_pose(const VarlinkCall& call, ReplyPtr reply);
  void redo_pose(const VarlinkCall& call, ReplyPtr reply);
  void abort_session(const VarlinkCall& call, ReplyPtr reply);
  void get_result(const VarlinkCall& call, ReplyPtr reply);
  void list_sessions(const VarlinkCall& call, ReplyPtr reply);
  void export_session(const VarlinkCall& call, ReplyPtr reply);
  // Reads "session" and "pose_index" of ConfirmPose/SkipPose/RedoPose, finds the live
  // session and checks the caller may control it (owner or admin); on any failure it has
  // already replied with the error and returns null.
  std::shared_ptr<session::Session> pose_call_session(const VarlinkCall& call, const ReplyPtr& reply,
                                                      std::optional<int>& pose) const;

  ServiceContext& ctx_;
  SessionRegistry& sessions_;
  const FlashMethods& flash_;
};

}  // namespace calib::service

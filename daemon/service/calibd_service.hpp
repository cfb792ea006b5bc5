// The io.calibd method handlers (proto/control/io.calibd.varlink) on the VarlinkServer, and
// the glue that owns every Session: it routes device samples and arrivals/departures from
// the DevicePool to sessions, persists everything sessions report (SessionObserver) in the
// Store before broadcasting events to subscribers, restores unfinished sessions after a
// restart, and runs direct flash writes (WriteCalibration) with their own verification pose.
// Everything runs on the event-loop thread; blocking device requests go to the Executor.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "calib/flash/commit_flow.hpp"
#include "calib/pool/device_pool.hpp"
#include "calib/runtime/executor.hpp"
#include "calib/session/session.hpp"
#include "calib/store/store.hpp"
#include "calib/runtime/event_loop.hpp"
#include "varlink_server.hpp"

namespace calib::control {

struct ServiceOptions {
  session::SessionOptions defaults;  // thresholds, collect_s, verify_s, ... from the config file
};

class CalibdService final : public session::SessionObserver {
 public:
  CalibdService(runtime::EventLoop& loop, VarlinkServer& server, store::Store& store, runtime::Executor& executor,
                ServiceOptions options);
  ~CalibdService() override;

  void register_methods();
  // Re-creates every unfinished session from the store (paused until its devices attach).
  Result<int> restore_sessions();
  void set_pool(pool::DevicePool* pool) { pool_ = pool; }

  // DevicePool callbacks.
  void on_attached(const pool::PoolDevice& device);
  void on_detached(const std::string& serial);
  void on_samples(const std::string& serial, std::span<const proto::Sample> samples);
  // Periodic: session timeouts and direct-write verification deadlines.
  void tick();

  // SessionObserver
  void on_event(const std::string& session_id, const nlohmann::json& event) override;
  void on_pose_window(const std::string& session_id, const std::string& serial, int pose_index,
                      const solver::PoseWindow& window) override;
  void on_pose_status(const std::string& session_id, int pose_index, session::PoseStatus status) override;
  void on_outcome(const std::string& session_id, const session::DeviceOutcome& outcome) override;
  void on_flash_write(const std::string& session_id, const std::string& serial, std::uint32_t uid,
                      std::optional<std::uint32_t> old_generation, std::optional<std::uint32_t> new_generation,
                      const std::string& error) override;
  void on_state(const std::string& session_id, session::SessionState state, double wall_s) override;

 private:
  using ReplyPtr = std::shared_ptr<VarlinkReply>;
  struct Subscriber {
    std::uint64_t token = 0;
    ReplyPtr reply;
  };
  void list_devices(const VarlinkCall& call, ReplyPtr reply);
  void describe_device(const VarlinkCall& call, ReplyPtr reply);
  void start_session(const VarlinkCall& call, ReplyPtr reply);
  void subscribe(const VarlinkCall& call, ReplyPtr reply);
  void confirm_pose(const VarlinkCall& call, ReplyPtr reply);
  void skip_pose(const VarlinkCall& call, ReplyPtr reply);
  void redo_pose(const VarlinkCall& call, ReplyPtr reply);
  void abort_session(const VarlinkCall& call, ReplyPtr reply);
  void get_result(const VarlinkCall& call, ReplyPtr reply);
  void write_calibration(const VarlinkCall& call, ReplyPtr reply);
  void read_calibration(const VarlinkCall& call, ReplyPtr reply);
  void export_session(const VarlinkCall& call, ReplyPtr reply);
  void list_sessions(const VarlinkCall& call, ReplyPtr reply);

  std::shared_ptr<session::Session> make_session(const std::string& id, session::SessionOptions options,
                                                 std::vector<session::SlotSpec> slots);
  std::shared_ptr<session::Session> active_session_of(const std::string& serial) const;
  std::shared_ptr<session::Session> find_session(const std::string& id) const;
  // Reads "session" and "pose_index" of ConfirmPose/SkipPose/RedoPose and finds the live
  // session; on any failure it has already replied with the error and returns null.
  std::shared_ptr<session::Session> pose_call_session(const VarlinkCall& call, const ReplyPtr& reply,
                                                      std::optional<int>& pose, bool pose_required) const;
  nlohmann::json device_json(const pool::PoolDevice& d) const;
  void finish_direct_write(const std::string& serial, const std::string& id, const ReplyPtr& reply,
                           const flash::CommitOutcome& outcome);
  Result<nlohmann::json> export_json(const std::string& session_id);
  void log_store_error(const Result<void>& r, const char* what);
  void reply_missing_device(const ReplyPtr& reply, const std::string& id);

  runtime::EventLoop& loop_;
  VarlinkServer& server_;
  store::Store& store_;
  runtime::Executor& executor_;
  ServiceOptions options_;
  pool::DevicePool* pool_ = nullptr;
  std::map<std::string, std::shared_ptr<session::Session>> sessions_;  // this run's sessions
  std::map<std::string, std::vector<Subscriber>> subscribers_;
  std::map<std::string, std::shared_ptr<flash::CommitFlow>> direct_writes_;  // serial → WriteCalibration
  std::uint64_t next_token_ = 1;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace calib::control

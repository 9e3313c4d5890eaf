#include "autonomy/mission/mission.h"

namespace shark::autonomy {

const char* to_string(MissionKind m) {
  switch (m) {
    case MissionKind::FSAC:
      return "fsac";
    case MissionKind::Autocross:
      return "autocross";
    case MissionKind::Trackdrive:
      return "trackdrive";
    case MissionKind::Acceleration:
      return "acceleration";
    case MissionKind::Skidpad:
      return "skidpad";
  }
  return "?";
}

int mission_laps(MissionKind m) {
  switch (m) {
    case MissionKind::FSAC:
      return 2;
    case MissionKind::Autocross:
      return 1;
    case MissionKind::Trackdrive:
      return 10;
    case MissionKind::Acceleration:
    case MissionKind::Skidpad:
      return 1;
  }
  return 1;
}

void AsStateMachine::update(double t_s, const AsSignals& signals, bool mission_done,
                            bool standstill, bool fault) {
  if (state_ == AsState::Emergency) return;
  // RES stop wins from every state (also Finished, per FS rules); a fault
  // only matters while the system could move the car.
  if (signals.res_emergency ||
      (fault && (state_ == AsState::Ready || state_ == AsState::Driving))) {
    state_ = AsState::Emergency;
    return;
  }
  switch (state_) {
    case AsState::Off:
      state_ = AsState::Ready;
      ready_since_s_ = t_s;
      break;
    case AsState::Ready:
      if (signals.res_go && t_s - ready_since_s_ >= cfg_.ready_wait_s) state_ = AsState::Driving;
      break;
    case AsState::Driving:
      if (mission_done && standstill) state_ = AsState::Finished;
      break;
    case AsState::Finished:
    case AsState::Emergency:
      break;
  }
}

}  // namespace shark::autonomy

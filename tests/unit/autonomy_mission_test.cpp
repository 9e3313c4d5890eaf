#include <gtest/gtest.h>

#include <string>

#include "autonomy/mission/mission.h"

using namespace shark::autonomy;

TEST(Mission, NamesAndLaps) {
  EXPECT_EQ(std::string(to_string(MissionKind::FSAC)), "fsac");
  EXPECT_EQ(std::string(to_string(MissionKind::Skidpad)), "skidpad");
  EXPECT_EQ(mission_laps(MissionKind::FSAC), 2);
  EXPECT_EQ(mission_laps(MissionKind::Autocross), 1);
  EXPECT_EQ(mission_laps(MissionKind::Trackdrive), 10);
  EXPECT_EQ(mission_laps(MissionKind::Acceleration), 1);
}

TEST(AsStateMachine, NormalRun) {
  AsStateMachine as({});
  EXPECT_EQ(as.state(), AsState::Off);
  as.update(1.0, {}, false, true, false);
  EXPECT_EQ(as.state(), AsState::Ready);
  EXPECT_DOUBLE_EQ(as.ready_since_s(), 1.0);
  // Go before the 5 s wait is ignored.
  as.update(3.0, {.res_go = true}, false, true, false);
  EXPECT_EQ(as.state(), AsState::Ready);
  as.update(5.99, {.res_go = true}, false, true, false);
  EXPECT_EQ(as.state(), AsState::Ready);
  as.update(6.0, {.res_go = true}, false, true, false);
  EXPECT_EQ(as.state(), AsState::Driving);
  // Done but still moving: keep driving (braking); done and stopped: finished.
  as.update(30.0, {}, true, false, false);
  EXPECT_EQ(as.state(), AsState::Driving);
  as.update(31.0, {}, false, true, false);
  EXPECT_EQ(as.state(), AsState::Driving);
  as.update(32.0, {}, true, true, false);
  EXPECT_EQ(as.state(), AsState::Finished);
  // Finished is terminal for go and faults.
  as.update(33.0, {.res_go = true}, false, false, true);
  EXPECT_EQ(as.state(), AsState::Finished);
}

TEST(AsStateMachine, ResStopFromAnyStateIsTerminalEmergency) {
  auto drive_to = [](AsState target) {
    AsStateMachine as({});
    if (target == AsState::Off) return as;
    as.update(0.0, {}, false, true, false);
    if (target == AsState::Ready) return as;
    as.update(6.0, {.res_go = true}, false, true, false);
    if (target == AsState::Driving) return as;
    as.update(20.0, {}, true, true, false);
    return as;
  };
  for (AsState s : {AsState::Off, AsState::Ready, AsState::Driving, AsState::Finished}) {
    AsStateMachine as = drive_to(s);
    ASSERT_EQ(as.state(), s);
    as.update(50.0, {.res_emergency = true}, false, true, false);
    EXPECT_EQ(as.state(), AsState::Emergency) << to_string(s);
    as.update(60.0, {.res_go = true}, true, true, false);
    EXPECT_EQ(as.state(), AsState::Emergency);
  }
}

TEST(AsStateMachine, FaultWhileDrivingOrReadyIsEmergency) {
  AsStateMachine ready({});
  ready.update(0.0, {}, false, true, false);
  ready.update(1.0, {}, false, true, true);
  EXPECT_EQ(ready.state(), AsState::Emergency);
  AsStateMachine driving({});
  driving.update(0.0, {}, false, true, false);
  driving.update(6.0, {.res_go = true}, false, true, false);
  driving.update(7.0, {}, false, false, true);
  EXPECT_EQ(driving.state(), AsState::Emergency);
}

cmake_minimum_required(VERSION 3.16)
project(tail_ilc_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/MotionProfile.msg"
  "msg/Trajectory.msg"
  "msg/FeedforwardSignal.msg"
  "msg/AxisResult.msg"
  "msg/TrialResult.msg"
  "msg/AxisRecord.msg"
  "msg/ExpertRecord.msg"
  "msg/TrialMetrics.msg"
  "msg/FeedforwardServed.msg"
  "srv/GenerateTrajectory.srv"
  "srv/GenerateSequence.srv"
  "srv/GetTrajectorySet.srv"
  "srv/RunTrial.srv"
  "srv/GetFeedforward.srv"
  "action/LearnFeedforward.action"
  DEPENDENCIES std_msgs action_msgs
)

if(BUILD_TESTING)
  # `colcon test`: this package's file of the suite (tests/): the interfaces as users see them
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME interfaces
    COMMAND ${Python3_EXECUTABLE} -m pytest -ra --strict-markers
      --junit-xml=${CMAKE_BINARY_DIR}/test_results/${PROJECT_NAME}/interfaces.xunit.xml
      ${CMAKE_CURRENT_SOURCE_DIR}/../../tests/test_interfaces.py
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/../..)
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()

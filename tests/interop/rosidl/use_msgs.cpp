// Built against the C++ code that ROS 2's own generators make of msg/: a C++
// node would use the messages this way.
#include <cstdio>
#include <string>

#include "mini_decision_msgs/msg/action_command.hpp"
#include "mini_decision_msgs/msg/agenda_event.hpp"
#include "mini_decision_msgs/msg/decision_state.hpp"
#include "mini_decision_msgs/msg/touch.hpp"

using namespace mini_decision_msgs::msg;

static_assert(ActionCommand::ACTION_NONE == 0, "a zeroed command is no action");
static_assert(ActionCommand::ACTION_SLEEP == 1, "action ids follow Table 4 from 1 (docs/spec.md)");
static_assert(ActionCommand::ACTION_TELL_REMINDER == 10, "action ids follow Table 4 from 1");
static_assert(AgendaEvent::KIND_REMINDER == 2 && AgendaEvent::PRIORITY_HIGH == 3, "agenda");
static_assert(Touch::SENSOR_BELLY == 0, "sensors");

int main() {
  ActionCommand cmd;
  cmd.header.frame_id = "mini";
  cmd.action = ActionCommand::ACTION_TALK;
  cmd.action_name = "talk";
  cmd.action_values.assign(10, 1.5f);
  cmd.agenda_text = "take your pills";
  DecisionState state;
  state.tick = 42;
  std::string yaml = to_yaml(cmd) + to_yaml(state);
  if (yaml.find("action_name: \"talk\"") == std::string::npos ||
      yaml.find("agenda_text: \"take your pills\"") == std::string::npos || state.tick != 42) {
    std::fprintf(stderr, "C++: unexpected YAML:\n%s\n", yaml.c_str());
    return 1;
  }
  std::printf("C++: ActionCommand and DecisionState built, %zu bytes of YAML\n", yaml.size());
  return 0;
}

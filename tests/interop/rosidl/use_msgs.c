/* Built against the C code that ROS 2's own generators make of msg/, linked
 * with their generated functions: a C (rcl) node would use them this way. */
#include <stdio.h>
#include <stdlib.h>

#include "rosidl_runtime_c/primitives_sequence_functions.h"
#include "rosidl_runtime_c/string_functions.h"

#include "mini_decision_msgs/msg/action_command.h"
#include "mini_decision_msgs/msg/decision_state.h"

#define check(cond) \
  do { \
    if (!(cond)) { \
      fprintf(stderr, "C: check failed: %s\n", #cond); \
      exit(1); \
    } \
  } while (0)

int main(void) {
  mini_decision_msgs__msg__ActionCommand * cmd = mini_decision_msgs__msg__ActionCommand__create();
  check(cmd);
  check(cmd->action == mini_decision_msgs__msg__ActionCommand__ACTION_NONE);
  cmd->action = mini_decision_msgs__msg__ActionCommand__ACTION_TELL_REMINDER;
  check(rosidl_runtime_c__String__assign(&cmd->action_name, "tell reminder"));
  check(rosidl_runtime_c__float__Sequence__init(&cmd->action_values, 10));
  mini_decision_msgs__msg__ActionCommand * copy = mini_decision_msgs__msg__ActionCommand__create();
  check(mini_decision_msgs__msg__ActionCommand__copy(cmd, copy));
  check(mini_decision_msgs__msg__ActionCommand__are_equal(cmd, copy));
  check(copy->action == 10 && copy->action_values.size == 10);
  check(rosidl_runtime_c__String__assign(&cmd->agenda_text, "take your pills"));
  check(!mini_decision_msgs__msg__ActionCommand__are_equal(cmd, copy));
  mini_decision_msgs__msg__ActionCommand__destroy(copy);
  mini_decision_msgs__msg__ActionCommand__destroy(cmd);
  mini_decision_msgs__msg__DecisionState * st = mini_decision_msgs__msg__DecisionState__create();
  check(st);
  mini_decision_msgs__msg__DecisionState__destroy(st);
  printf("C: ActionCommand created, copied, compared and destroyed\n");
  return 0;
}

// What a middleware sees of the messages: the C++ type support handle (the
// one rclcpp passes to rmw) resolves, through the introspection type support,
// to ActionCommand's members, which must be argv[1] (the .msg file's fields,
// in order, space-separated).
#include <cstdio>
#include <cstring>
#include <string>

#include "mini_decision_msgs/msg/action_command.hpp"
#include "rosidl_typesupport_cpp/message_type_support.hpp"
#include "rosidl_typesupport_introspection_cpp/identifier.hpp"
#include "rosidl_typesupport_introspection_cpp/message_introspection.hpp"

int main(int argc, char **argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: typesupport 'FIELD FIELD...'\n");
    return 2;
  }
  using mini_decision_msgs::msg::ActionCommand;
  const rosidl_message_type_support_t *ts =
      rosidl_typesupport_cpp::get_message_type_support_handle<ActionCommand>();
  const rosidl_message_type_support_t *intro = get_message_typesupport_handle(
      ts, rosidl_typesupport_introspection_cpp::typesupport_identifier);
  if (intro == nullptr) {
    std::fprintf(stderr, "no introspection type support for ActionCommand\n");
    return 1;
  }
  auto *members =
      static_cast<const rosidl_typesupport_introspection_cpp::MessageMembers *>(intro->data);
  std::string names;
  for (uint32_t i = 0; i < members->member_count_; ++i) {
    names += std::string(i ? " " : "") + members->members_[i].name_;
  }
  if (std::strcmp(members->message_namespace_, "mini_decision_msgs::msg") != 0 ||
      std::strcmp(members->message_name_, "ActionCommand") != 0 ||
      names != argv[1]) {
    std::fprintf(stderr, "introspection: %s::%s {%s}, expected {%s}\n",
                 members->message_namespace_, members->message_name_, names.c_str(), argv[1]);
    return 1;
  }
  std::printf("C++ type support: %s::%s {%s}\n", members->message_namespace_,
              members->message_name_, names.c_str());
  return 0;
}

"""What a Python (rclpy) node sees of mini_decision_msgs after a colcon build:
the generated classes, the .msg constants, and the C extension that carries
their type support (what rclpy hands to rmw) loads."""

import sys
from pathlib import Path

from mini_decision_msgs.msg import ActionCommand, AgendaEvent, DecisionState, Touch


def msg_fields(path):
    """Field names of a .msg file, in order (constants and comments skipped)."""
    out = []
    for line in Path(path).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line and "=" not in line:
            out.append(line.split()[1])
    return out


def main(msg_dir):
    for cls in (ActionCommand, AgendaEvent, DecisionState, Touch):
        want = msg_fields(Path(msg_dir) / f"{cls.__name__}.msg")
        got = list(cls.get_fields_and_field_types())
        assert got == want, f"{cls.__name__}: {got} != {want}"
        cls.__import_type_support__()
        assert cls._TYPE_SUPPORT is not None, f"{cls.__name__} has no type support"
    assert ActionCommand.ACTION_SLEEP == 0 and ActionCommand.ACTION_TELL_REMINDER == 9
    assert AgendaEvent.KIND_REMINDER == 2 and AgendaEvent.PRIORITY_HIGH == 3
    cmd = ActionCommand(action=ActionCommand.ACTION_TALK, action_name="talk", tick=42)
    cmd.action_values = [1.5] * 10
    cmd.header.frame_id = "mini"
    assert cmd == ActionCommand(
        header=cmd.header, action=4, action_name="talk", tick=42, action_values=[1.5] * 10
    )
    try:
        cmd.action = 300
    except AssertionError:
        pass
    else:
        raise AssertionError("uint8 action accepted 300")
    print("Python: 4 message classes match msg/, type support loaded, constants and checks hold")


if __name__ == "__main__":
    main(sys.argv[1])

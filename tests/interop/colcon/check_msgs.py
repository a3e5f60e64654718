"""What a Python (rclpy) node sees of mini_decision_msgs after a colcon build:
the generated classes, the .msg constants, and the C extension that carries
their type support (what rclpy hands to rmw) loads."""

import sys
from pathlib import Path

from mini_decision_msgs.msg import ActionCommand, AgendaEvent, DecisionState, Touch


def parse_msg(path):
    """Field names of a .msg file, in order, and its constants' values."""
    fields, constants = [], {}
    for line in Path(path).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        if "=" in line:
            name, value = line.split(None, 1)[1].split("=", 1)
            constants[name.strip()] = value.strip()
        else:
            fields.append(line.split()[1])
    return fields, constants


def main(msg_dir):
    constants = 0
    for cls in (ActionCommand, AgendaEvent, DecisionState, Touch):
        want, values = parse_msg(Path(msg_dir) / f"{cls.__name__}.msg")
        got = list(cls.get_fields_and_field_types())
        assert got == want, f"{cls.__name__}: {got} != {want}"
        for name, value in values.items():
            have = getattr(cls, name)
            assert str(have) == value.strip('"'), f"{cls.__name__}.{name} = {have!r}, .msg: {value}"
            constants += 1
        cls.__import_type_support__()
        assert cls._TYPE_SUPPORT is not None, f"{cls.__name__} has no type support"
    assert ActionCommand().action == ActionCommand.ACTION_NONE == 0
    assert ActionCommand.ACTION_SLEEP == 1 and ActionCommand.ACTION_TELL_REMINDER == 10
    cmd = ActionCommand(action=ActionCommand.ACTION_TALK, action_name="talk", tick=42)
    cmd.action_values = [1.5] * 10
    cmd.header.frame_id = "mini"
    assert cmd == ActionCommand(
        header=cmd.header, action=5, action_name="talk", tick=42, action_values=[1.5] * 10
    )
    try:
        cmd.action = 300
    except AssertionError:
        pass
    else:
        raise AssertionError("uint8 action accepted 300")
    print(f"Python: 4 message classes match msg/ ({constants} constants), type support loaded")


if __name__ == "__main__":
    main(sys.argv[1])

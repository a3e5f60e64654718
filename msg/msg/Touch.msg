# A press or release on one of Mini's touch sensors (published by the touch
# driver on /mini/touch). A press during the action request_affect is the
# affect the robot asked for.

uint8 SENSOR_BELLY=0
uint8 SENSOR_LEFT_SHOULDER=1
uint8 SENSOR_RIGHT_SHOULDER=2

std_msgs/Header header
# One of the SENSOR_ constants.
uint8 sensor
# True on press, false on release.
bool pressed

# Emergency stop as received on the CAN bus; latches STOP in the controller.
std_msgs/Header header
bool active
string source

# A named detail of an event or a report (values are text, as in diagnostic_msgs/KeyValue).
string key
string value

// Start the run when the world opens: viewers that phase a TimeSensor with startTime 0 on the
// epoch get it stopped on the first frame and restarted on the second (set_startTime is ignored
// while a TimeSensor is active); then this ticker switches itself off.
var frame = 0;

function set_time(value) {
  frame += 1;
  if (frame == 1) stopTime_changed = value;
  if (frame == 2) {
    startTime_changed = value;
    tickEnabled_changed = false;
  }
}

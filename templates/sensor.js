// vrmlgen sphere sensor of {{ agent }}: SPD against boxes and planes, SSD against spheres,
// cylinders and other agents, as in the simulation; drives the agent's colour (SPD's first, then
// another agent's, then SSD's).
// objects: [kind, x, y, z, a, b, c, d] per object; kind 0 sphere (a = radius), 1 box (a, b, c =
// half sizes, d = yaw), 2 cylinder (a = radius, b = half height), 3 plane (a, b, c = normal,
// d = offset D), 4 agent (a = radius).
var objects = [];
var px = 0, py = 0, pz = 0;

function initialize() {
  for (var i = 0; i < data.length; i += 8) {
    objects.push([data[i], data[i + 1], data[i + 2], data[i + 3], data[i + 4], data[i + 5], data[i + 6], data[i + 7]]);
  }
  px = start.x; py = start.y; pz = start.z;
  update();
}

function set_position(value) {
  px = value.x; py = value.y; pz = value.z;
  update();
}
{% for index in moving %}
function set_object{{ index }}(value) {
  objects[{{ index }}][1] = value.x; objects[{{ index }}][2] = value.y; objects[{{ index }}][3] = value.z;
  update();
}
{% endfor %}
function boxDistance(qx, qy, qz) {
  var ox = Math.max(qx, 0), oy = Math.max(qy, 0), oz = Math.max(qz, 0);
  return Math.sqrt(ox * ox + oy * oy + oz * oz) + Math.min(Math.max(qx, Math.max(qy, qz)), 0);
}

function surfaceDistance(o) {
  var vx = px - o[1], vy = py - o[2], vz = pz - o[3];
  if (o[0] == 0 || o[0] == 4) return Math.sqrt(vx * vx + vy * vy + vz * vz) - o[4];
  if (o[0] == 1) {
    var c = Math.cos(o[7]), s = Math.sin(o[7]);
    return boxDistance(Math.abs(c * vx - s * vz) - o[4], Math.abs(vy) - o[5], Math.abs(s * vx + c * vz) - o[6]);
  }
  if (o[0] == 2) return boxDistance(Math.sqrt(vx * vx + vz * vz) - o[4], Math.abs(vy) - o[5], -Infinity);
  return o[4] * px + o[5] * py + o[6] * pz + o[7];
}

function update() {
  var spd = false, ssd = false, agent = false;
  for (var i = 0; i < objects.length; i++) {
    if (surfaceDistance(objects[i]) <= sensor) {
      if (objects[i][0] == 1 || objects[i][0] == 3) spd = true; else if (objects[i][0] == 4) agent = true; else ssd = true;
    }
  }
  color_changed = spd ? spdColor : (agent ? agentColor : (ssd ? ssdColor : baseColor));
}

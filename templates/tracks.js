// vrmlgen tracks: a crowd page's motion, decoded once from its compact binary (vrmlgen/writers/tracks.py)
// and shown at a fraction of the run as the interpolators it stands for would show it.
// setter(def, field, colour) gives the function (x, y, z) that sets that field of that node.
async function vrmlgenTracks(tracks, setter) {
  var text = atob(tracks.data), bytes = new Uint8Array(text.length);
  for (var i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
  var buffer = await new Response(new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"))).arrayBuffer();
  var table = new Float64Array(buffer, 0, tracks.keys), ints = new Int32Array(buffer, 8 * tracks.keys);
  var linear = kind(tracks.linear, 0, false), n = linear.count;
  var values = new Float64Array(3 * n);
  for (var t = 0; t < linear.set.length; t++) {  // each key's position: the sum of its deltas
    for (var k = linear.start[t], x = 0, y = 0, z = 0; k < linear.start[t + 1]; k++) {
      var d = n + 3 * k;
      x += ints[d]; y += ints[d + 1]; z += ints[d + 2];
      values[3 * k] = x * tracks.quantum; values[3 * k + 1] = y * tracks.quantum; values[3 * k + 2] = z * tracks.quantum;
    }
  }
  var step = kind(tracks.step, 4 * n, true), colours = ints.subarray(4 * n + step.count);

  function kind(targets, offset, colour) {  // keys, where each track's begin, and its setter
    var start = new Int32Array(targets.length + 1);
    for (var t = 0; t < targets.length; t++) start[t + 1] = start[t] + targets[t][2];
    var count = start[targets.length], key = new Float64Array(count);
    for (var k = 0; k < count; k++) key[k] = table[ints[offset + k]];
    return { start: start, count: count, key: key, cursor: start.slice(0, -1), shown: new Float64Array(3 * targets.length).fill(NaN),
             set: targets.map(function (target) { return setter(target[0], target[1], colour); }) };
  }
  function segment(track, t, f) {  // the last key at or before f (the first key before them all)
    var c = track.cursor[t], first = track.start[t], last = track.start[t + 1] - 1, key = track.key;
    while (c < last && key[c + 1] <= f) c++;
    while (c > first && key[c] > f) c--;
    track.cursor[t] = c;
    return c;
  }
  return function show(f) {
    for (var t = 0; t < linear.set.length; t++) {
      var c = segment(linear, t, f), a = 3 * c, w = 0;
      if (c < linear.start[t + 1] - 1 && f > linear.key[c]) w = (f - linear.key[c]) / (linear.key[c + 1] - linear.key[c]);
      var b = w > 0 ? a + 3 : a;
      var x = values[a] + w * (values[b] - values[a]), y = values[a + 1] + w * (values[b + 1] - values[a + 1]),
          z = values[a + 2] + w * (values[b + 2] - values[a + 2]);
      var shown = linear.shown, i = 3 * t;  // a node is only told of a change
      if (x !== shown[i] || y !== shown[i + 1] || z !== shown[i + 2]) { shown[i] = x; shown[i + 1] = y; shown[i + 2] = z; linear.set[t](x, y, z); }
    }
    for (var s = 0; s < step.set.length; s++) {
      var p = colours[segment(step, s, f)];
      if (p !== step.shown[s]) { step.shown[s] = p; step.set[s].apply(null, tracks.palette[p]); }
    }
  };
}

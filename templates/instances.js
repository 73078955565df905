// vrmlgen instances: a crowd's bodies in X_ITE's InstancedShapes (vrmlgen/writers/instances.py).
// Each geometry keeps its bodies' positions and colours in typed arrays; once a frame every
// InstancedShape of its colours gets the positions of the bodies of that colour, in their order.
// setter(def, field) gives the function that moves a body or changes its colour, or null for a
// node that is no instanced body.
function vrmlgenInstances(scene, instances) {
  var slot = {}, bodies = instances.bodies.map(function (defs, k) {
    defs.forEach(function (def, i) { slot[def] = [k, i]; });
    return { positions: new Float32Array(3 * defs.length), group: Int32Array.from(instances.start[k]), changed: true };
  });
  var groups = instances.groups.map(function (group) {
    return { node: scene.getNamedNode(group[0]), geometry: group[1], colour: group[2],
             translations: new Float32Array(3 * instances.bodies[group[1]].length) };
  });
  function recolour(k, i, r, g, b) {
    groups.forEach(function (group, n) {
      var c = group.colour;
      if (group.geometry === k && Math.abs(c[0] - r) + Math.abs(c[1] - g) + Math.abs(c[2] - b) < 1e-4) bodies[k].group[i] = n;
    });
    bodies[k].changed = true;
  }
  return {
    setter: function (def, field) {
      var body = field === "diffuseColor" ? slot[instances.materials[def]] : slot[def];
      if (!body) return null;
      var k = body[0], i = body[1], positions = bodies[k].positions;
      if (field === "diffuseColor") return function (r, g, b) { recolour(k, i, r, g, b); };
      return function (x, y, z) { positions[3 * i] = x; positions[3 * i + 1] = y; positions[3 * i + 2] = z; bodies[k].changed = true; };
    },
    draw: function () {  // the frame's positions to the InstancedShapes of their bodies' colours
      var counts = new Int32Array(groups.length);
      bodies.forEach(function (body) {
        if (!body.changed) return;
        for (var i = 0; i < body.group.length; i++) {
          var n = body.group[i];
          groups[n].translations.set(body.positions.subarray(3 * i, 3 * i + 3), 3 * counts[n]++);
        }
      });
      groups.forEach(function (group, n) {
        if (bodies[group.geometry].changed) group.node.getField("translations").setValue(group.translations.subarray(0, 3 * counts[n]));
      });
      bodies.forEach(function (body) { body.changed = false; });
    }
  };
}

// The trial viewer of a prehension-rs report: one recorded trial drawn on a <canvas>, with
// play, pause, a scrub slider, rotation by drag and zoom by the mouse wheel. Plain JavaScript, no library: every
// collider is a convex shape, so each is drawn as the filled convex hull of points on its
// surface, projected orthographically, far shapes first. The report embeds the trace as
// JSON in <script id="trace" type="application/json">; nothing is fetched.
(function () {
  "use strict";
  var COLOURS = { arm: [76, 115, 176], hand: [225, 225, 218], object: [255, 128, 13],
    table: [222, 184, 135] };
  var trace = JSON.parse(document.getElementById("trace").textContent);
  var canvas = document.getElementById("viewer");
  var ctx = canvas.getContext("2d");
  var slider = document.getElementById("scrub");
  var button = document.getElementById("play");
  var label = document.getElementById("frame-label");
  var frames = trace.time_s.length;
  var nLinks = trace.links.length;
  var view = { yaw: -2.2, pitch: 0.45, zoom: 1.4 };
  var frame = frames - 1;
  var playing = false;
  var timer = null;

  // Points on a unit sphere: rings of latitude plus the two poles.
  var SPHERE = (function () {
    var pts = [[0, 0, 1], [0, 0, -1]];
    for (var i = 1; i < 6; i++) {
      var lat = Math.PI * (i / 6 - 0.5);
      for (var j = 0; j < 12; j++) {
        var lon = 2 * Math.PI * j / 12;
        pts.push([Math.cos(lat) * Math.cos(lon), Math.cos(lat) * Math.sin(lon), Math.sin(lat)]);
      }
    }
    return pts;
  })();

  function add(a, b) { return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]; }
  function scale(a, s) { return [a[0] * s, a[1] * s, a[2] * s]; }
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function cross(a, b) {
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  }
  function unit(a) { var n = Math.hypot(a[0], a[1], a[2]) || 1; return scale(a, 1 / n); }

  function ball(c, r) { return SPHERE.map(function (u) { return add(c, scale(u, r)); }); }

  function ring(c, axis, r) {
    var helper = Math.abs(axis[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0];
    var e1 = unit(cross(axis, helper)), e2 = cross(axis, e1), out = [];
    for (var k = 0; k < 16; k++) {
      var a = 2 * Math.PI * k / 16;
      out.push(add(c, add(scale(e1, r * Math.cos(a)), scale(e2, r * Math.sin(a)))));
    }
    return out;
  }

  // The points of one shape in its body's frame.
  function shapePoints(s) {
    if (s.kind === "ball") { return ball(s.centre_m, s.radius_m); }
    if (s.kind === "capsule") { return ball(s.a_m, s.radius_m).concat(ball(s.b_m, s.radius_m)); }
    if (s.kind === "ellipsoid") {
      return SPHERE.map(function (u) {
        return add(s.centre_m, [u[0] * s.radii_m[0], u[1] * s.radii_m[1], u[2] * s.radii_m[2]]);
      });
    }
    if (s.kind === "cylinder") {
      var axis = unit(sub(s.b_m, s.a_m));
      return ring(s.a_m, axis, s.radius_m).concat(ring(s.b_m, axis, s.radius_m));
    }
    if (s.kind === "cuboid") {
      var h = s.half_m, c = Math.cos(s.rot_y_rad || 0), sn = Math.sin(s.rot_y_rad || 0), pts = [];
      for (var i = 0; i < 8; i++) {
        var x = (i & 1 ? 1 : -1) * h[0], y = (i & 2 ? 1 : -1) * h[1], z = (i & 4 ? 1 : -1) * h[2];
        pts.push(add(s.centre_m, [c * x + sn * z, y, -sn * x + c * z]));
      }
      return pts;
    }
    return [];
  }

  // Every drawn part: its points in its body's frame, which pose moves it, its colour.
  var parts = [];
  trace.links.forEach(function (link, i) {
    link.shapes.forEach(function (s) {
      parts.push({ pts: shapePoints(s), body: i, colour: COLOURS[link.hand ? "hand" : "arm"] });
    });
  });
  trace.object.shapes.forEach(function (s) {
    parts.push({ pts: shapePoints(s), body: nLinks, colour: COLOURS.object });
  });
  parts.push({ pts: shapePoints(trace.table), body: -1, colour: COLOURS.table });

  function rotate(q, v) {
    // v rotated by the unit quaternion q = (x, y, z, w).
    var t = scale(cross(q, v), 2);
    return add(add(v, scale(t, q[3])), cross(q, t));
  }

  function pose(body, f) {
    if (body < 0) { return null; }
    var src = body === nLinks ? trace.object_pose[f] : trace.link_poses[f];
    var o = body === nLinks ? 0 : 7 * body;
    return [src.slice(o, o + 3), src.slice(o + 3, o + 7)];
  }

  function hull(points) {
    // Andrew's monotone chain over [x, y] pairs.
    var p = points.slice().sort(function (a, b) { return a[0] - b[0] || a[1] - b[1]; });
    function turn(o, a, b) { return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]); }
    var lower = [], upper = [];
    p.forEach(function (q) {
      while (lower.length > 1 && turn(lower[lower.length - 2], lower[lower.length - 1], q) <= 0) {
        lower.pop();
      }
      lower.push(q);
    });
    for (var i = p.length - 1; i >= 0; i--) {
      while (upper.length > 1 && turn(upper[upper.length - 2], upper[upper.length - 1], p[i]) <= 0) {
        upper.pop();
      }
      upper.push(p[i]);
    }
    return lower.slice(0, -1).concat(upper.slice(0, -1));
  }

  function draw() {
    var cy = Math.cos(view.yaw), sy = Math.sin(view.yaw);
    var cp = Math.cos(view.pitch), sp = Math.sin(view.pitch);
    var forward = [cp * cy, cp * sy, -sp];
    var right = unit(cross(forward, [0, 0, 1]));
    var up = cross(right, forward);
    var px = view.zoom * Math.min(canvas.width, canvas.height) / trace.view_span_m;
    var centre = trace.view_centre_m;
    var drawn = parts.map(function (part) {
      var p = pose(part.body, frame), depth = 0;
      var flat = part.pts.map(function (v) {
        var w = p ? add(p[0], rotate(p[1], v)) : v, d = sub(w, centre);
        var z = d[0] * forward[0] + d[1] * forward[1] + d[2] * forward[2];
        depth += z;
        return [canvas.width / 2 + px * (d[0] * right[0] + d[1] * right[1] + d[2] * right[2]),
          canvas.height / 2 - px * (d[0] * up[0] + d[1] * up[1] + d[2] * up[2])];
      });
      // The table is drawn first when seen from above (everything of interest is on it).
      var mean = part.body < 0 ? (view.pitch > 0 ? Infinity : -Infinity) : depth / flat.length;
      return { poly: hull(flat), depth: mean, colour: part.colour };
    });
    drawn.sort(function (a, b) { return b.depth - a.depth; });
    ctx.fillStyle = "#f4f6f8";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    drawn.forEach(function (d) {
      var near = isFinite(d.depth) ? d.depth : 0;
      var shade = Math.max(0.55, Math.min(1.0, 0.8 - 2.0 * near));
      var c = d.colour.map(function (v) { return Math.round(v * shade); });
      ctx.beginPath();
      d.poly.forEach(function (q, k) { if (k) { ctx.lineTo(q[0], q[1]); } else { ctx.moveTo(q[0], q[1]); } });
      ctx.closePath();
      ctx.fillStyle = "rgb(" + c.join(",") + ")";
      ctx.fill();
      ctx.strokeStyle = "rgba(30,30,30,0.6)";
      ctx.lineWidth = 0.7;
      ctx.stroke();
    });
    var grasp = trace.grasped ? (trace.grasped[frame] ? ", grasped" : "") : "";
    label.textContent = "step " + frame + " of " + (frames - 1) + ", t = " +
      trace.time_s[frame].toFixed(2) + " s" + grasp;
    slider.value = String(frame);
    canvas.setAttribute("data-frame", String(frame));
  }

  function stop() {
    playing = false;
    if (timer !== null) { clearInterval(timer); timer = null; }
    button.textContent = "play";
  }

  function play() {
    if (frame >= frames - 1) { frame = 0; }
    playing = true;
    button.textContent = "pause";
    timer = setInterval(function () {
      if (frame >= frames - 1) { stop(); return; }
      frame += 1;
      draw();
    }, 1000 * trace.frame_dt_s);
  }

  button.addEventListener("click", function () { if (playing) { stop(); } else { play(); } });
  slider.max = String(frames - 1);
  slider.addEventListener("input", function () { stop(); frame = Number(slider.value); draw(); });
  var drag = null;
  canvas.addEventListener("pointerdown", function (e) {
    drag = [e.clientX, e.clientY];
    try {
      canvas.setPointerCapture(e.pointerId);
    } catch (err) {
      // A pointer that is not active (a synthetic event) cannot be captured: drag anyway.
    }
  });
  canvas.addEventListener("pointermove", function (e) {
    if (!drag) { return; }
    view.yaw -= 0.01 * (e.clientX - drag[0]);
    view.pitch = Math.max(-1.4, Math.min(1.4, view.pitch + 0.01 * (e.clientY - drag[1])));
    drag = [e.clientX, e.clientY];
    draw();
  });
  canvas.addEventListener("pointerup", function () { drag = null; });
  canvas.addEventListener("wheel", function (e) {
    e.preventDefault();
    view.zoom = Math.max(0.5, Math.min(8, view.zoom * (e.deltaY < 0 ? 1.15 : 1 / 1.15)));
    draw();
  }, { passive: false });
  draw();
  var box = canvas.getBoundingClientRect();
  canvas.setAttribute("data-rect", [box.left + window.scrollX, box.top + window.scrollY,
    box.width, box.height].map(Math.round).join(","));
  // Read by tests and scripts: the viewer has drawn, and how many frames the trace holds.
  canvas.setAttribute("data-frames", String(frames));
})();

// The scene side of the transpressor pages (static view and explorer), around meshcat's viewer.
// Coordinates in the metadata are the robot's base frame (z up); meshcat's root node maps them
// into three.js's y-up world, so labels are projected through that node.
"use strict";
var TV = (function () {
  function splitPath(p) { return p.split("/").filter(function (s) { return s.length > 0; }); }

  function b64bytes(s) {
    var bin = atob(s), out = new Uint8Array(bin.length);
    for (var k = 0; k < bin.length; k++) out[k] = bin.charCodeAt(k);
    return out;
  }

  function createViewer(div) {
    var viewer = new MeshCat.Viewer(div);
    if (viewer.gui) viewer.gui.close();  // meshcat's scene tree: available, folded away
    return viewer;
  }

  function load(viewer, commands) {
    commands.forEach(function (c) { viewer.handle_command_bytearray(b64bytes(c)); });
    viewer.set_dirty();
  }

  function setVisible(viewer, node, visible) {
    viewer.handle_command({ type: "set_property", path: node, property: "visible", value: visible });
  }

  function shown(viewer, node) {
    var o = viewer.scene_tree.find(splitPath(node)).object;
    for (; o; o = o.parent) if (!o.visible) return false;
    return true;
  }

  // Same construction as viz.scene.fit_camera, with the real aspect of the 3D pane.
  function fitCamera(viewer, cam) {
    var az = cam.azimuth * Math.PI / 180, el = cam.elevation * Math.PI / 180;
    var back = [Math.sin(az) * Math.cos(el), -Math.cos(az) * Math.cos(el), Math.sin(el)];
    var right = [-back[1], back[0], 0], rn = Math.hypot(right[0], right[1]);
    right = [right[0] / rn, right[1] / rn, 0];
    var up = [back[1] * right[2] - back[2] * right[1], back[2] * right[0] - back[0] * right[2], back[0] * right[1] - back[1] * right[0]];
    var c = [0, 1, 2].map(function (k) { return (cam.lo[k] + cam.hi[k]) / 2; });
    var pane = viewer.dom_element, wpx = Math.max(pane.clientWidth, 1), hpx = Math.max(pane.clientHeight, 1);
    viewer.set_3d_pane_size(wpx, hpx);  // meshcat sizes the canvas to the window's height, not the pane's
    var th = Math.tan(cam.fov * Math.PI / 360), aspect = wpx / hpx, du = 0, dr = 0, db = 0;
    [cam.lo[0], cam.hi[0]].forEach(function (x) { [cam.lo[1], cam.hi[1]].forEach(function (y) { [cam.lo[2], cam.hi[2]].forEach(function (z) {
      var d = [x - c[0], y - c[1], z - c[2]];
      var dot = function (v) { return Math.abs(d[0] * v[0] + d[1] * v[1] + d[2] * v[2]); };
      du = Math.max(du, dot(up)); dr = Math.max(dr, dot(right)); db = Math.max(db, dot(back));
    }); }); });
    du *= 1.08;  // room for the labels above the top row and meshcat's controls bar
    var dist = 1.04 * (Math.max(du / th, dr / (th * aspect)) + 0.5 * db);  // half the depth: the box's near corners are mostly empty
    // The camera's parent frame is three.js's y-up world, where (x, y, z) of the base frame is
    // (x, z, -y); the orbit controls look at their target in that frame.
    var yup = function (v) { return [v[0], v[2], -v[1]]; };
    var eye = yup([c[0] + dist * back[0], c[1] + dist * back[1], c[2] + dist * back[2]]);
    viewer.set_transform(["Cameras", "default"], [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
    var p = ["Cameras", "default", "rotated", "<object>"];
    viewer.set_property(p, "fov", cam.fov);
    viewer.set_property(p, "position", eye);
    if (viewer.controls) { viewer.controls.target.set.apply(viewer.controls.target, yup(c)); viewer.controls.update(); }
    viewer.set_dirty();
  }

  // HTML labels that follow 3D anchors; hidden with their node.
  function Labels(viewer, container) {
    this.viewer = viewer; this.container = container; this.items = [];
    var self = this;
    (function tick() { self.update(); requestAnimationFrame(tick); })();
  }
  Labels.prototype.set = function (items) {
    this.container.innerHTML = "";
    var self = this;
    this.items = items.map(function (it) {
      var d = document.createElement("div");
      d.className = "label" + (it.cls ? " " + it.cls : "");
      d.textContent = it.text;
      if (it.colour) d.style.borderColor = it.colour;
      if (it.ik !== undefined) d.dataset.ik = it.ik;
      self.container.appendChild(d);
      return { div: d, pos: it.pos, node: it.node };
    });
  };
  Labels.prototype.update = function () {
    var viewer = this.viewer, cam = viewer.camera;
    if (!this.items.length || !cam) return;
    var root = viewer.scene_tree.find(["meshcat"]).object;
    root.updateMatrixWorld(true);
    cam.updateMatrixWorld(true);
    var V = cam.position.constructor, w = this.container.clientWidth, h = this.container.clientHeight;
    this.items.forEach(function (it) {
      var v = root.localToWorld(new V(it.pos[0], it.pos[1], it.pos[2])).project(cam);
      var ok = v.z < 1 && Math.abs(v.x) < 1.2 && Math.abs(v.y) < 1.2 && (!it.node || shown(viewer, it.node));
      it.div.style.display = ok ? "" : "none";
      if (ok) it.div.style.transform = "translate(" + ((v.x + 1) / 2 * w) + "px," + ((1 - v.y) / 2 * h) + "px) translate(-50%,-100%)";
    });
  };

  function signs(s) { return "c3" + (s[0] > 0 ? "+" : s[0] < 0 ? "-" : "0") + " B" + (s[1] > 0 ? "+" : s[1] < 0 ? "-" : "0"); }

  function solutionLabels(meta) {
    return meta.solutions.map(function (s) {
      return { text: s.i + " " + (meta.layout === "grid" ? s.short : ""), colour: s.colour, pos: s.label, node: s.node, ik: s.i };
    });
  }

  // Legend entries [data-class]: click toggles the class's robots.
  function legend(viewer, ul, meta, onToggle) {
    ul.innerHTML = "";
    meta.classes.forEach(function (c) {
      var li = document.createElement("li");
      li.dataset.class = c.k;
      li.dataset.shown = "true";
      li.setAttribute("role", "button");
      li.title = "show / hide class " + c.k;
      li.innerHTML = '<span class="swatch"></span><span class="cname"></span>';
      li.querySelector(".swatch").style.background = c.colour;
      li.querySelector(".cname").textContent = (c.singular ? "near-singular " : "class " + c.k + ": ") + signs(c.signs) + "  (IKS " + c.members.join(", ") + ")";
      li.addEventListener("click", function () {
        var on = li.dataset.shown !== "true";
        li.dataset.shown = String(on);
        li.classList.toggle("off", !on);
        setVisible(viewer, c.node, on);
        if (onToggle) onToggle(c.k, on);
      });
      ul.appendChild(li);
    });
  }

  // Loops a certified path: the moving robot's placements per frame, det J(t) plotted with a cursor.
  function Player(viewer, path, canvas, readout, period) {
    this.viewer = viewer; this.path = path; this.canvas = canvas; this.readout = readout;
    this.period = period || 4000; this.running = false;
  }
  Player.prototype.start = function () {
    var self = this;
    this.running = true;
    this.t0 = performance.now();
    (function step(now) {
      if (!self.running) return;
      var P = self.period; self.show((((now - self.t0) % P) + P) % P / P);  // rAF time may precede t0
      requestAnimationFrame(step);
    })(this.t0);
  };
  Player.prototype.stop = function () { this.running = false; };
  Player.prototype.show = function (u) {
    var p = this.path, n = p.frames.length, k = Math.max(0, Math.min(n - 1, Math.floor(u * n))), viewer = this.viewer;
    p.nodes.forEach(function (node, g) {
      viewer.handle_command({ type: "set_transform", path: node, matrix: p.frames[k][g] });
    });
    viewer.set_dirty();
    this.frame = k;
    if (this.readout) this.readout.textContent = readout(p, k);
    if (p.segments && this.onSegment) {
      var j = segmentAt(p, p.t[k]);
      if (j !== this.segment) { this.segment = j; this.onSegment(j, p.segments[j]); }
    }
    if (this.canvas) plotDet(this.canvas, p, k);
  };

  // A plan's segment at time t (the last one starting at or before t).
  function segmentAt(p, t) {
    var j = 0;
    p.segments.forEach(function (sg, i) { if (sg.t0 <= t) j = i; });
    return j;
  }

  function readout(p, k) {
    var text = "t = " + p.t[k].toFixed(2) + "   det J = " + p.det_j[k].toFixed(4);
    if (!p.segments) return text + "   (certified |det J| \u2265 " + p.bound.toPrecision(3) + ")";
    var j = segmentAt(p, p.t[k]), sg = p.segments[j];
    return text + "   segment " + (j + 1) + "/" + p.segments.length + ": " + sg.kind +
      (p.s[k] === null ? " (tool off the path)" : "   s = " + p.s[k].toFixed(3));
  }

  // Plays a plan's segments: the title says what the current one is, the list marks it.
  function segmentTitle(sg) {
    return sg.kind === "reconfigure"
      ? "reconfigure: certified change of solution, |det J| \u2265 " + sg.bound.toPrecision(3) + " (branch " + sg.branch[0] + " \u2192 " + sg.branch[1] + ")"
      : "follow branch " + sg.branch + " along the tool path (" + (sg.certified ? "every step certified" : "steps partly sampled, not all certified") + ")";
  }

  function segmentList(ol, p) {
    ol.innerHTML = "";
    p.segments.forEach(function (sg, i) {
      var li = document.createElement("li");
      li.className = "segment " + sg.kind;
      li.dataset.kind = sg.kind;
      li.textContent = sg.label;
      ol.appendChild(li);
    });
    return function (j) {
      Array.prototype.forEach.call(ol.children, function (li, i) { li.classList.toggle("current", i === j); });
    };
  }

  function plotDet(canvas, p, k) {
    var g = canvas.getContext("2d"), W = canvas.width, H = canvas.height, m = 24;
    var lo = Math.min(0, Math.min.apply(null, p.det_j)), hi = Math.max(0, Math.max.apply(null, p.det_j));
    var pad = 0.08 * (hi - lo || 1); lo -= pad; hi += pad;
    var X = function (t) { return m + t * (W - m - 6); }, Y = function (v) { return 6 + (hi - v) / (hi - lo) * (H - m - 6); };
    g.clearRect(0, 0, W, H);
    if (p.segments) {
      // a reconfiguration: a shaded band over its time, its own |det J| bound inside it;
      // a tick at every segment boundary
      p.segments.forEach(function (sg) {
        if (sg.kind === "reconfigure") {
          g.fillStyle = "rgba(0,114,178,0.13)";
          g.fillRect(X(sg.t0), 4, X(sg.t1) - X(sg.t0), H - m - 2);
          g.fillStyle = "rgba(200,60,60,0.18)";
          g.fillRect(X(sg.t0), Y(sg.bound), X(sg.t1) - X(sg.t0), Y(-sg.bound) - Y(sg.bound));
        }
        g.strokeStyle = "#0072b2"; g.lineWidth = 1;
        g.beginPath(); g.moveTo(X(sg.t0), 4); g.lineTo(X(sg.t0), H - m + 2); g.stroke();
      });
    } else {
      g.fillStyle = "rgba(200,60,60,0.15)";  // |det J| < bound: the band the certificate excludes
      g.fillRect(X(0), Y(p.bound), X(1) - X(0), Y(-p.bound) - Y(p.bound));
    }
    g.strokeStyle = "#888"; g.lineWidth = 1;
    g.beginPath(); g.moveTo(X(0), Y(0)); g.lineTo(X(1), Y(0)); g.stroke();
    g.strokeStyle = "#222"; g.lineWidth = 2; g.beginPath();
    p.det_j.forEach(function (v, i) { var x = X(p.t[i]), y = Y(v); if (i) g.lineTo(x, y); else g.moveTo(x, y); });
    g.stroke();
    g.strokeStyle = "#d55e00"; g.lineWidth = 2;
    g.beginPath(); g.moveTo(X(p.t[k]), 4); g.lineTo(X(p.t[k]), H - m + 2); g.stroke();
    g.fillStyle = "#333"; g.font = "11px sans-serif";
    g.fillText("det J(t)", m, H - 6); g.fillText("0", 4, Y(0) + 4); g.fillText("t = 1", W - 34, H - 6);
  }

  // Loops a plan (viz.scene.plan_scene's record); returns the Player.
  function playPlan(viewer, path, title, ol, canvas, readoutDiv) {
    var mark = segmentList(ol, path), player = new Player(viewer, path, canvas, readoutDiv, 6000);
    ol.hidden = false;
    player.onSegment = function (j, sg) { title.textContent = segmentTitle(sg); title.dataset.kind = sg.kind; mark(j); };
    player.start();
    return player;
  }

  function header(meta) {
    document.getElementById("title").textContent = meta.title;
    var d = meta.design;
    if (meta.layout === "plan") {
      document.getElementById("info").textContent = "design a2 = " + d.a2 + ", d4 = " + d.d4 + ", a5 = " + d.a5 + ", d1 = " + d.d1 +
        "  \u00b7  tool path: " + meta.pose + "  \u00b7  " + meta.count + " segments (looping; ghosts at start and end)";
      return;
    }
    document.getElementById("info").textContent =
      "design a2 = " + d.a2 + ", d4 = " + d.d4 + ", a5 = " + d.a5 + ", d1 = " + d.d1 +
      "  \u00b7  pose: " + meta.pose + "  \u00b7  " + meta.count + " IKS (" + meta.method + " solver)" +
      (meta.layout === "grid" ? "  \u00b7  one row per aspect class" : "");
  }

  function staticPage(data) {
    var meta = data.meta, viewer = createViewer(document.getElementById("scene"));
    window.viewer = viewer;
    load(viewer, data.commands);
    header(meta);
    fitCamera(viewer, meta.camera);
    var refit = function () { fitCamera(viewer, (meta.path && meta.path.camera) || meta.camera); };
    window.addEventListener("resize", refit);
    window.addEventListener("load", refit);  // after meshcat's own onload sizing
    var labels = new Labels(viewer, document.getElementById("labels"));
    labels.set(solutionLabels(meta));
    legend(viewer, document.getElementById("legend"), meta);
    document.getElementById("messages").textContent = (data.messages || []).slice(1).join("\n");  // [0] is the count
    if (meta.path && meta.path.segments) {
      document.getElementById("path-box").hidden = false;
      playPlan(viewer, meta.path, document.getElementById("path-title"), document.getElementById("plan-segments"),
               document.getElementById("detj-plot"), document.getElementById("detj-readout"));
      fitCamera(viewer, meta.path.camera);
      labels.set([]);
      document.getElementById("legend-box").hidden = true;
    } else if (meta.path) {
      var box = document.getElementById("path-box");
      box.hidden = false;
      document.getElementById("path-title").textContent = "IKS " + meta.path.i + " \u2192 " + meta.path.j + ": " + meta.path.reason + " (looping; ghosts at both ends)";
      setVisible(viewer, "/meshcat/ik", false);
      fitCamera(viewer, meta.path.camera);
      labels.set([]);
      new Player(viewer, meta.path, document.getElementById("detj-plot"), document.getElementById("detj-readout")).start();
    }
    return viewer;
  }

  return { createViewer: createViewer, load: load, setVisible: setVisible, shown: shown, fitCamera: fitCamera,
           Labels: Labels, legend: legend, Player: Player, playPlan: playPlan, header: header, signs: signs,
           solutionLabels: solutionLabels, staticPage: staticPage };
})();

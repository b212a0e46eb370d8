// The explorer page: inputs -> /api/solve -> meshcat scene, solutions table, legend, pair matrix.
"use strict";
(function () {
  var FIELDS = { x: "pose-x", y: "pose-y", z: "pose-z", roll: "pose-roll", pitch: "pose-pitch", yaw: "pose-yaw",
                 a2: "a2", d4: "d4", a5: "a5", d1: "d1" };
  var viewer = TV.createViewer(document.getElementById("scene"));
  var labels = new TV.Labels(viewer, document.getElementById("labels"));
  var state = { token: 0, meta: null, pairs: null, query: null, selected: null, solo: false, player: null, hiddenClasses: {} };
  window.viewer = viewer;
  window.explorer = state;

  function $(id) { return document.getElementById(id); }
  function message(text, busy) { var m = $("message"); m.textContent = text || ""; m.classList.toggle("busy", !!busy); }

  function query() {
    var parts = [];
    for (var k in FIELDS) parts.push(k + "=" + encodeURIComponent($(FIELDS[k]).value));
    return parts.join("&");
  }

  // The server's token (in the page it served): sent with every API call as a header, which
  // no other site's page can add (an <img src> or a form cannot). The address bar drops it;
  // a reload gets in with the cookie the page load set.
  var TOKEN = document.querySelector('meta[name="transpressor-token"]').content;
  if (location.search.indexOf("token=") >= 0) history.replaceState(null, "", location.pathname);

  function getJSON(url, signal) {
    return fetch(url, { headers: { "X-Transpressor-Token": TOKEN }, credentials: "omit", signal: signal }).then(function (r) {
      return r.json().then(function (body) {
        if (!r.ok) throw new Error(body.error || ("HTTP " + r.status));
        return body;
      });
    });
  }

  function fmt(v, d) { return (v === null || v === undefined) ? "" : Number(v).toFixed(d); }

  function solve() {
    var token = ++state.token, q = query();
    if (planAbort) { abortPlan(); planInfo("", false); }
    stopPath();
    message("solving\u2026", true);
    getJSON("/api/solve?" + q).then(function (res) {
      if (token !== state.token) return;  // a newer input has been given meanwhile
      state.meta = res.meta; state.pairs = res.pairs; state.query = q; state.selected = null; state.solo = false;
      state.hiddenClasses = {};
      showStart();
      TV.load(viewer, res.commands);
      TV.fitCamera(viewer, res.meta.camera);
      labels.set(TV.solutionLabels(res.meta));
      TV.legend(viewer, $("legend"), res.meta, function (k, on) {
        state.hiddenClasses[k] = !on;
        renderRowClasses();
      });
      renderTable();
      renderPairs();
      message(res.meta.count === 0 ? (res.meta.infinite ? "a continuum of IKS at this pose: none drawn" : "unreachable pose: no IKS") : "");
      $("summary").textContent = res.meta.count + " IKS (" + res.meta.method + " solver) of " + res.meta.pose;
      document.title = "Transpressor explorer: " + res.meta.count + " IKS";
      searchPairs(token);
    }).catch(function (e) {
      if (token === state.token) message("error: " + e.message + "  (the previous result is still shown)");
    });
  }

  function renderTable() {
    var tb = $("solutions").querySelector("tbody");
    tb.innerHTML = "";
    state.meta.solutions.forEach(function (s) {
      var tr = document.createElement("tr");
      tr.dataset.ik = s.i;
      tr.dataset.class = s.class;
      var cells = [s.i].concat(s.q.map(function (v) { return fmt(v, 3); }));
      cells.forEach(function (c) { var td = document.createElement("td"); td.textContent = c; tr.appendChild(td); });
      var name = document.createElement("td"); name.className = "name"; name.textContent = s.name; name.title = s.name; tr.appendChild(name);
      var cls = document.createElement("td");
      cls.innerHTML = '<span class="swatch"></span>';
      cls.querySelector(".swatch").style.background = s.colour;
      cls.appendChild(document.createTextNode(TV.signs(s.signs)));
      tr.appendChild(cls);
      [fmt(s.det_j, 4), s.residual.toExponential(1)].forEach(function (c) { var td = document.createElement("td"); td.textContent = c; tr.appendChild(td); });
      tr.addEventListener("click", function () { select(s.i, true); });
      tb.appendChild(tr);
    });
  }

  function renderRowClasses() {
    document.querySelectorAll("#solutions tbody tr").forEach(function (tr) {
      tr.classList.toggle("hidden-class", !!state.hiddenClasses[tr.dataset.class]);
    });
  }

  // Row click: show that robot alone; the same row again shows all. Keys step through them.
  function select(i, toggle) {
    stopPath();
    var sols = state.meta.solutions;
    if (toggle && state.selected === i && state.solo) { state.solo = false; state.selected = null; }
    else { state.selected = i; state.solo = true; }
    sols.forEach(function (s) { TV.setVisible(viewer, s.node, !state.solo || s.i === state.selected); });
    document.querySelectorAll("#solutions tbody tr").forEach(function (tr) {
      tr.classList.toggle("selected", state.solo && Number(tr.dataset.ik) === state.selected);
    });
    showStart();
    if (state.solo) {
      var s = sols[i];
      $("pair-info").textContent = "IKS " + i + ": " + s.name + ", class " + TV.signs(s.signs) + ", det J = " + fmt(s.det_j, 4);
    }
  }

  document.addEventListener("keydown", function (e) {
    if (!state.meta || !state.meta.count || (e.target && e.target.tagName === "INPUT")) return;
    var step = { ArrowDown: 1, n: 1, j: 1, ArrowUp: -1, p: -1, k: -1 }[e.key];
    if (!step) return;
    e.preventDefault();
    var n = state.meta.count, cur = state.selected === null ? (step > 0 ? -1 : 0) : state.selected;
    select(((cur + step) % n + n) % n, false);
  });

  function renderPairs() {
    var t = $("pairs"), n = state.meta.count;
    t.innerHTML = "";
    if (!n) return;
    var head = document.createElement("tr");
    head.appendChild(document.createElement("th"));
    for (var j = 0; j < n; j++) { var th = document.createElement("th"); th.textContent = j; head.appendChild(th); }
    t.appendChild(head);
    for (var i = 0; i < n; i++) {
      var tr = document.createElement("tr"), th0 = document.createElement("th");
      th0.textContent = i; tr.appendChild(th0);
      for (var j2 = 0; j2 < n; j2++) {
        var td = document.createElement("td");
        td.dataset.i = i; td.dataset.j = j2;
        if (i === j2) td.className = "diag";
        else td.addEventListener("click", onPairClick);
        tr.appendChild(td);
      }
      t.appendChild(tr);
    }
    for (var a = 0; a < n; a++) for (var b = 0; b < n; b++) if (a !== b) setPair(a, b, state.pairs[a][b]);
  }

  function setPair(i, j, v) {
    state.pairs[i][j] = v;
    var td = $("pairs").querySelector('td[data-i="' + i + '"][data-j="' + j + '"]');
    if (!td) return;
    td.dataset.status = v.status;
    td.textContent = { certified: "\u25a0", impossible: "\u00d7", pending: "\u2026", not_found: "?" }[v.status] || "";
    td.title = i + " \u2192 " + j + ": " + v.status + (v.bound ? " (|det J| \u2265 " + v.bound.toPrecision(3) + ")" : "") + ": " + v.reason;
  }

  // The same-class pairs, one after the other (the server has one worker): fills the matrix.
  function searchPairs(token) {
    var todo = [], n = state.meta.count;
    for (var i = 0; i < n; i++) for (var j = i + 1; j < n; j++) if (state.pairs[i][j].status === "pending") todo.push([i, j]);
    (function next() {
      if (token !== state.token || !todo.length) return;
      var ij = todo.shift();
      getJSON("/api/path?" + state.query + "&i=" + ij[0] + "&j=" + ij[1]).then(function (v) {
        if (token !== state.token) return;
        setPair(ij[0], ij[1], v); setPair(ij[1], ij[0], v);
        next();
      }).catch(function (e) { if (token === state.token) message("error: " + e.message); });
    })();
  }

  function onPairClick(e) {
    var i = Number(e.currentTarget.dataset.i), j = Number(e.currentTarget.dataset.j), v = state.pairs[i][j];
    var info = $("pair-info");
    if (v.status === "certified") {
      info.textContent = "IKS " + i + " \u2192 " + j + ": certified singularity-free, |det J| \u2265 " + v.bound.toPrecision(3) + " (" + v.reason + ")";
      playPath(i, j);
    } else if (v.status === "impossible") {
      info.textContent = "IKS " + i + " \u2192 " + j + ": impossible without crossing a singularity: " + v.reason +
        " (classes " + TV.signs(state.meta.solutions[i].signs) + " and " + TV.signs(state.meta.solutions[j].signs) + ")";
    } else {
      info.textContent = "IKS " + i + " \u2192 " + j + ": " + v.status + ": " + v.reason;
    }
  }

  // Replace the solutions by a playback scene (a certified path or a plan) and frame it.
  function enterPlayback(res) {
    stopPath();
    viewer.handle_command({ type: "delete", path: "/meshcat/path" });
    TV.setVisible(viewer, "/meshcat/ik", false);
    TV.load(viewer, res.commands);
    TV.fitCamera(viewer, res.path.camera);
    labels.set([]);
    $("path-box").hidden = false;
  }

  function playPath(i, j) {
    var token = state.token;
    message("loading the path\u2026", true);
    getJSON("/api/path?" + state.query + "&i=" + i + "&j=" + j + "&full=1").then(function (res) {
      if (token !== state.token) return;
      message("");
      enterPlayback(res);
      $("path-title").textContent = "IKS " + i + " \u2192 " + j + ": " + res.reason + " (looping; ghosts at both ends)";
      state.player = new TV.Player(viewer, res.path, $("detj-plot"), $("detj-readout"));
      state.player.start();
    }).catch(function (e) { message("error: " + e.message); });
  }

  function stopPath() {
    if (!state.player) return;
    state.player.stop();
    state.player = null;
    viewer.handle_command({ type: "delete", path: "/meshcat/path" });
    TV.setVisible(viewer, "/meshcat/ik", true);
    $("path-box").hidden = true;
    $("plan-segments").hidden = true;
    $("path-title").dataset.kind = "";
    if (state.meta) { TV.fitCamera(viewer, state.meta.camera); labels.set(TV.solutionLabels(state.meta)); }
  }
  $("stop-path").addEventListener("click", stopPath);

  // The tool path box: a linear move from the current pose to the end pose, planned from the
  // selected IKS (a row shown alone) or from any.
  var END = { end_x: "end-x", end_y: "end-y", end_z: "end-z", end_roll: "end-roll", end_pitch: "end-pitch", end_yaw: "end-yaw" };
  function planStart() { return state.solo && state.selected !== null ? String(state.selected) : "any"; }
  function showStart() {
    $("plan-start").textContent = planStart() === "any" ? "from any IKS (click a row to start from it)" : "from IKS " + state.selected;
  }
  function planInfo(text, bad) { var d = $("plan-info"); d.textContent = text; d.classList.toggle("bad", !!bad); }
  // A plan whose answer the page would no longer show is aborted: its connection closes and
  // the server stops that work (a certified plan can take minutes).
  var planAbort = null;
  function abortPlan() { if (planAbort) { planAbort.abort(); planAbort = null; } }
  function runPlan() {
    abortPlan();
    var ctl = planAbort = new AbortController();
    function done() { if (planAbort === ctl) planAbort = null; }
    var token = state.token, certify = $("plan-certify").checked, parts = [state.query || query()];
    for (var k in END) parts.push(k + "=" + encodeURIComponent($(END[k]).value));
    parts.push("start=" + planStart());
    if (certify) parts.push("certify=1");
    planInfo("planning (" + (certify ? "certifying every step" : "steps sampled") + ")\u2026", false);
    getJSON("/api/plan?" + parts.join("&"), ctl.signal).then(function (res) {
      done();
      if (token !== state.token) return;
      if (!res.feasible) { planInfo("no plan: " + res.reason + "\n" + res.summary, true); return; }
      enterPlayback(res);
      state.player = TV.playPlan(viewer, res.path, $("path-title"), $("plan-segments"), $("detj-plot"), $("detj-readout"));
      planInfo(res.reason + "; follow steps " + (res.steps === "certified" ? "certified where proven" : "sampled, not certified") +
               ", reconfigurations certified; plan certified: " + res.certified, false);
    }).catch(function (e) { done(); if (e.name !== "AbortError") planInfo("error: " + e.message, true); });
  }
  $("plan").addEventListener("click", runPlan);

  // Every edit recomputes, once typing pauses (a burst of input events is one request).
  var timer = null;
  // A "change" event on blur after typing repeats the last query: not recomputed, so it keeps
  // the selected row (the plan's start).
  function soon() { clearTimeout(timer); timer = setTimeout(function () { if (query() !== state.query) solve(); }, 150); }
  for (var k in FIELDS) {
    $(FIELDS[k]).addEventListener("change", soon);
    $(FIELDS[k]).addEventListener("input", soon);
  }
  function reset() {
    return getJSON("/api/default").then(function (d) {
      for (var k in FIELDS) $(FIELDS[k]).value = d[k];
      for (var e in END) $(END[e]).value = d[e.slice(4)] + (e === "end_z" ? 0.2 : 0);  // a short move up
      solve();
    });
  }
  $("reset").addEventListener("click", reset);
  window.addEventListener("resize", function () {
    var cam = state.player ? state.player.path.camera : state.meta && state.meta.camera;
    if (cam) TV.fitCamera(viewer, cam);
  });
  reset();
})();

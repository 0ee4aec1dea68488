// The HIVEMind console's status display (seed 7.6.2), live over the console's websocket.
// The world frame has x westward and y southward; the map is drawn north up, east right,
// so a world point (x, y) is drawn at (-x, y) in SVG's y-down coordinates.
(function () {
  "use strict";
  const SVGNS = "http://www.w3.org/2000/svg";
  const COLOURS = ["#35d0ff", "#ff5cd6", "#ff9d2e", "#b6ff3b", "#c9a2ff", "#5cffc4", "#ffb3b3",
                   "#ffe08a", "#8fd0ff"];
  const initial = window.HIVEMIND_INITIAL || {};
  let map = initial.map || null;
  let state = initial.state || null;
  let socket = null;

  const $ = (id) => document.getElementById(id);
  const sx = (x) => -x;
  const sy = (y) => y;
  const colourOf = (id) => COLOURS[(id - 1 + COLOURS.length * 10) % COLOURS.length];

  function svg(tag, attrs, parent) {
    const e = document.createElementNS(SVGNS, tag);
    for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
    if (parent) parent.appendChild(e);
    return e;
  }
  function html(tag, text, cls, parent) {
    const e = document.createElement(tag);
    if (text !== undefined && text !== null) e.textContent = text;
    if (cls) e.className = cls;
    if (parent) parent.appendChild(e);
    return e;
  }
  function clear(e) { while (e.firstChild) e.removeChild(e.firstChild); }
  function landmark(i) { return map && map.landmarks[i] ? map.landmarks[i] : null; }

  // ------------------------------------------------------------------ the map
  function drawMap() {
    const corridors = $("layer-corridors"), nodes = $("layer-nodes"), s = $("map");
    clear(corridors); clear(nodes);
    if (!map || !map.landmarks || map.landmarks.length === 0) {
      $("map-note").textContent = "No map: start the console with --map WORLD.toml to draw one.";
      s.setAttribute("viewBox", "-6 -4 12 8");
      return;
    }
    const xs = map.landmarks.map((l) => sx(l.x)), ys = map.landmarks.map((l) => sy(l.y));
    const m = 1.0, x0 = Math.min(...xs) - m, y0 = Math.min(...ys) - m;
    // node names are written to the right of their nodes: leave room for the longest
    const label = 0.5 + 0.24 * Math.max(...map.landmarks.map((l) => l.name.length + (l.name === map.exit ? 7 : 0)));
    s.setAttribute("viewBox", `${x0} ${y0} ${Math.max(...xs) + label - x0} ${Math.max(...ys) + m - y0}`);
    s.setAttribute("data-map", map.name);
    $("map-note").textContent = `map ${map.name}: ${map.landmarks.length} landmarks, ` +
      `${map.corridors.length} corridors`;
    for (const [a, b] of map.corridors) {
      const la = landmark(a), lb = landmark(b);
      svg("line", { id: `corridor-${a}-${b}`, class: "corridor", x1: sx(la.x), y1: sy(la.y),
                    x2: sx(lb.x), y2: sy(lb.y) }, corridors);
    }
    for (const l of map.landmarks) {
      const exit = l.name === map.exit;
      svg("circle", { id: `node-${l.i}`, class: exit ? "node exit" : "node", cx: sx(l.x),
                      cy: sy(l.y), r: 0.17, "data-name": l.name }, nodes);
      const t = svg("text", { class: "node-label", x: sx(l.x) + 0.24, y: sy(l.y) - 0.24 }, nodes);
      t.textContent = exit ? `${l.name} (exit)` : l.name;
    }
  }

  function drawCorridors() {
    const searched = new Set((state.searched || []).map(([a, b]) => `${a}-${b}`));
    for (const line of document.querySelectorAll("#layer-corridors line")) {
      const key = line.id.replace("corridor-", "");
      line.setAttribute("class", searched.has(key) ? "corridor searched" : "corridor");
    }
    const layer = $("layer-target");
    clear(layer);
    const t = state.target;
    if (!t || !landmark(t.a) || !landmark(t.b)) return;
    const la = landmark(t.a), lb = landmark(t.b);
    const ends = { x1: sx(la.x), y1: sy(la.y), x2: sx(lb.x), y2: sy(lb.y) };
    svg("line", { class: `target-halo ${t.colour}`, ...ends }, layer);
    svg("line", { id: "target", class: `target ${t.colour}`, "data-state": t.state,
                  "data-colour": t.colour, ...ends }, layer);
  }

  function drawRobots() {
    const layer = $("layer-robots");
    const shown = (state.robots || []).filter((r) => r.alive && r.pos);
    const keep = new Set(shown.map((r) => `robot-${r.id}`));
    for (const g of Array.from(layer.children)) if (!keep.has(g.id)) layer.removeChild(g);
    // Robots at the same place are fanned out so that each stays visible.
    const groups = new Map();
    for (const r of shown) {
      const key = `${Math.round(r.pos[0] * 3)}:${Math.round(r.pos[1] * 3)}`;
      if (!groups.has(key)) groups.set(key, []);
      groups.get(key).push(r);
    }
    for (const members of groups.values()) {
      members.forEach((r, k) => {
        const off = (k - (members.length - 1) / 2) * 0.62;
        let g = document.getElementById(`robot-${r.id}`);
        if (!g) {
          g = svg("g", { id: `robot-${r.id}`, class: "robot" }, layer);
          svg("polyline", { class: "nose", points: "0.2,-0.22 0.47,0 0.2,0.22" }, g);
          svg("circle", { class: "body", r: 0.27, fill: colourOf(r.id) }, g);
          svg("text", { class: "rid" }, g).textContent = String(r.id);
        }
        g.setAttribute("class", r.placed === "node" ? "robot at-node" : "robot");
        g.setAttribute("data-source", r.source_name || "");
        g.setAttribute("data-dest", r.dest_name || "");
        g.setAttribute("transform", `translate(${sx(r.pos[0]) + off * 0.6} ${sy(r.pos[1]) + off})`);
        const nose = g.querySelector(".nose");
        if (r.heading === null) {
          nose.setAttribute("visibility", "hidden");
        } else {
          const h = (r.heading * Math.PI) / 180;
          const angle = (Math.atan2(Math.sin(h), -Math.cos(h)) * 180) / Math.PI;
          nose.setAttribute("visibility", "visible");
          nose.setAttribute("transform", `rotate(${angle.toFixed(1)})`);
        }
      });
    }
    document.body.setAttribute("data-robots", shown.map((r) => r.id).join(","));
  }

  // ------------------------------------------------------------------ the side panel
  function cell(row, parts) {
    const td = html("td", null, null, row);
    for (const [text, cls] of parts) {
      if (text === "\n") { td.appendChild(document.createElement("br")); continue; }
      html("span", text, cls, td);
    }
    return td;
  }

  function drawTable() {
    const body = document.querySelector("#robots tbody");
    clear(body);
    if (!state.robots || state.robots.length === 0) {
      const tr = html("tr", null, null, body);
      const td = html("td", "No robot heard yet.", "small", tr);
      td.colSpan = 5;
      return;
    }
    for (const r of state.robots) {
      const tr = html("tr", null, r.alive ? "alive" : "dead", body);
      tr.id = `row-${r.id}`;
      const who = cell(tr, [[`robot ${r.id}`, null], ["\n"], [`boot ${r.incarnation}`, "small"]]);
      who.title = "boot: the robot's incarnation, larger at every restart";
      const sw = html("span", null, "swatch");
      sw.style.background = r.alive ? colourOf(r.id) : "transparent";
      who.insertBefore(sw, who.firstChild);
      if (r.alive) {
        cell(tr, [["alive", "ok"], ["\n"], [`heard ${r.last_heard_age.toFixed(1)} s ago`, "small"]]);
      } else {
        cell(tr, [["dead", "bad"], ["\n"], [`last heard ${r.last_heard_age.toFixed(1)} s ago`, "small"]]);
      }
      const hears = Object.entries(r.hears || {}).map(
        ([k, a]) => `${k === "0" ? "console" : "robot " + k} ${a.toFixed(1)} s`);
      const lag = r.transmit_lag === null ? "" : ` (${r.transmit_lag} s)`;
      cell(tr, r.alive ? [[r.hears_console ? `hears me${lag}` : "does not hear me",
                           r.hears_console ? "ok" : "bad"], ["\n"],
                          [hears.length ? `it hears ${hears.join(", ")}` : "it hears nobody", "small"]]
                       : [["—", "small"]]);
      cell(tr, [[`${r.rate.toFixed(1)}/s`, null], ["\n"], [`${r.datagrams} datagrams`, "small"]]);
      const where = [];
      if (r.alive && r.source !== null) {
        where.push([r.dest !== null && r.dest !== r.source ? `${r.source_name} → ${r.dest_name}`
                                                           : `at ${r.source_name}`, null]);
      } else where.push([r.alive ? "unknown" : "—", "small"]);
      if (r.alive && r.base_x !== null) where.push(["\n"], [`odometry ${r.base_x}, ${r.base_y} mm`, "small"]);
      if (r.sees_target) where.push(["\n"], [`sees ${state.argument}`, "ok"]);
      cell(tr, where);
    }
  }

  function drawKnowledge() {
    const k = $("knowledge");
    const parts = [];
    const names = (i) => (landmark(i) ? landmark(i).name : `L${i}`);
    if (state.searched && state.searched.length) {
      parts.push(`searched: ${state.searched.map(([a, b]) => `${names(a)}–${names(b)}`).join(", ")}`);
    }
    const t = state.target;
    if (t) {
      const seen = t.seen_by.length ? `seen by robot ${t.seen_by.join(", ")}` : "seen by no robot now";
      parts.push(`${t.object}: near ${t.names[0]}–${t.names[1]}, ${seen}`);
    }
    if (state.reloaded) parts.push(`reloaded from memory: ${state.reloaded}`);
    parts.push(`memory: ${state.stored} datagrams stored in ${state.db} (run ${state.run})`);
    k.textContent = parts.join(" · ");
  }

  function drawTranscript() {
    const box = $("transcript");
    clear(box);
    for (const entry of (state.transcript || []).slice(-12)) {
      html("div", `> ${entry.text}`, "you", box);
      for (const line of entry.lines) html("div", line, null, box);
    }
    box.scrollTop = box.scrollHeight;
  }

  function render() {
    if (!state) return;
    $("team-name").textContent = state.name || "HIVEMind";
    // The command in words; the role bindings it broadcasts, for who wants them, on hover.
    $("command-now").textContent = state.command ? `task: ${state.command}` : "no task";
    $("command-now").title = state.command
      ? `what the console broadcasts for it (word . roles): ${state.alist}` : "";
    $("clock").textContent = `t = ${Number(state.t).toFixed(1)} s`;
    $("run").textContent = state.run;
    drawCorridors();
    drawRobots();
    drawTable();
    drawKnowledge();
    drawTranscript();
  }

  // ------------------------------------------------------------------ the websocket
  function connect() {
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    socket = new WebSocket(`${scheme}://${location.host}/ws`);
    socket.onopen = () => { $("link").textContent = "live"; $("link").className = "link up"; };
    socket.onclose = () => {
      $("link").textContent = "disconnected"; $("link").className = "link down";
      setTimeout(connect, 1000);
    };
    socket.onmessage = (ev) => {
      const msg = JSON.parse(ev.data);
      if (msg.type === "map") { map = msg; drawMap(); render(); }
      else if (msg.type === "state") { state = msg; render(); }
    };
  }

  $("command-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    const input = $("command-input");
    const text = input.value.trim();
    if (text && socket && socket.readyState === WebSocket.OPEN) {
      socket.send(JSON.stringify({ command: text }));
      input.value = "";
    }
  });

  drawMap();
  render();
  connect();
})();

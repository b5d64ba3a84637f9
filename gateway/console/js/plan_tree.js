// The plan tree as SVG (VINE System 2's search tree, docs/planner.md): nodes with V, Q and N,
// edges with the subgoal, P(e | n) and S, the chosen path highlighted, and, on demand, the
// proposals the consistency filter rejected as ghost leaves. Layout is a plain tidy tree:
// leaves take consecutive columns in depth-first order, a parent sits over its children.

import { fmt, svg } from "./dom.js";

const COL = 150;
const ROW = 112;
const NODE_W = 132;
const NODE_H = 44;
const MARGIN = 24;
const LINE = 14; // a rejected proposal's line in its parent's stack

/** Columns and rows of every node and, when rejected proposals are given, of each parent's
 * stack of them (id `r<parent>`, a leaf of its own below the parent). Pure. */
export function layoutTree(nodes, edges, rejected = []) {
  const children = new Map();
  const link = (parent, child) => {
    if (!children.has(parent)) children.set(parent, []);
    children.get(parent).push(child);
  };
  const score = new Map(edges.map((e) => [e.child, e.score]));
  for (const node of nodes) if (node.parent !== null && node.parent !== undefined) link(node.parent, node.id);
  for (const list of children.values()) list.sort((a, b) => (score.get(b) ?? 0) - (score.get(a) ?? 0) || a - b);
  for (const parent of new Set(rejected.map((r) => r.parent))) link(parent, `r${parent}`);
  const depthOf = new Map(nodes.map((n) => [n.id, n.depth]));
  const pos = new Map();
  let column = 0;
  let deepest = 0;
  const place = (id, depth) => {
    deepest = Math.max(deepest, depth);
    const kids = children.get(id) || [];
    if (!kids.length) {
      pos.set(id, { col: column, row: depth });
      column += 1;
      return;
    }
    for (const kid of kids) place(kid, (depthOf.get(kid) ?? depth + 1));
    const cols = kids.map((k) => pos.get(k).col);
    pos.set(id, { col: (Math.min(...cols) + Math.max(...cols)) / 2, row: depth });
  };
  for (const root of nodes.filter((n) => n.parent === null || n.parent === undefined)) place(root.id, root.depth ?? 0);
  return { pos, columns: Math.max(column, 1), rows: deepest + 1 };
}

/** Node ids of the chosen path, root first, one per edge of `plan.edges` after it (the
 * plan's n_0 ... n_K): the leaf ranked 0 and its ancestors, less the <done> leaf of a
 * complete plan (its goal, drawn apart), or, from a planner that does not rank, the edges
 * of `plan.edges` followed from the root. */
export function pathNodeIds(plan) {
  const { nodes, edges } = plan.tree;
  const byId = new Map(nodes.map((n) => [n.id, n]));
  const leaf = nodes.find((n) => n.rank === 0);
  if (leaf) {
    const ids = [];
    for (let n = leaf; n; n = n.parent === null ? null : byId.get(n.parent)) ids.unshift(n.id);
    return ids.slice(0, plan.edges.length + 1);
  }
  const root = nodes.find((n) => n.parent === null);
  return root ? [root.id, ...followEdges(edges, root.id, plan.edges)] : [];
}

/** The <done> leaf a complete plan ends in, if it is in the tree. */
export function goalNodeId(plan) {
  const path = pathNodeIds(plan);
  const last = path[path.length - 1];
  const goal = plan.tree.nodes.find((n) => n.terminal && n.parent === last && (n.rank === 0 || n.rank === undefined || n.rank === null));
  return plan.complete && goal ? goal.id : null;
}

/** The nodes reached from `start` by following edges with these texts, as far as they go. */
export function followEdges(edges, start, texts) {
  const ids = [];
  let at = start;
  for (const text of texts) {
    const edge = edges.find((e) => e.parent === at && e.text === text);
    if (!edge) break;
    ids.push(edge.child);
    at = edge.child;
  }
  return ids;
}

const centre = (p) => ({ x: MARGIN + p.col * COL + NODE_W / 2, y: MARGIN + p.row * ROW });

function clip(text, n) {
  return text.length > n ? `${text.slice(0, n - 1)}…` : text;
}

/**
 * Draw `plan`'s tree into `root` (an <svg>). `onSelect(node)` on a node's click. Returns the
 * number of tree nodes drawn (rejected ghosts are not nodes).
 */
export function drawTree(root, plan, { showRejected, onSelect }) {
  const { nodes, edges } = plan.tree;
  const rejected = showRejected ? plan.tree.rejected : [];
  const { pos, columns, rows } = layoutTree(nodes, edges, rejected);
  const onPath = new Set(pathNodeIds(plan));
  const goal = goalNodeId(plan);
  root.setAttribute("width", String(Math.max(600, columns * COL + 2 * MARGIN)));
  const layers = { edges: svg("g", { class: "edges" }), nodes: svg("g", { class: "nodes" }) };
  for (const edge of edges) {
    const a = pos.get(edge.parent);
    const b = pos.get(edge.child);
    if (!a || !b) continue;
    const shape = edgeShape(edge, centre(a), centre(b), onPath.has(edge.parent) && onPath.has(edge.child));
    if (edge.child === goal) shape.classList.add("to-goal");
    layers.edges.append(shape);
  }
  let deepestStack = 0;
  for (const parent of new Set(rejected.map((r) => r.parent))) {
    const a = pos.get(parent);
    const b = pos.get(`r${parent}`);
    const stack = rejected.filter((r) => r.parent === parent);
    if (!a || !b) continue;
    layers.nodes.append(stackShape(stack, centre(a), centre(b)));
    deepestStack = Math.max(deepestStack, centre(b).y + stack.length * LINE);
  }
  for (const node of nodes) {
    const p = pos.get(node.id);
    if (!p) continue;
    const shape = nodeShape(node, centre(p), onPath.has(node.id), onSelect);
    if (node.id === goal) shape.classList.add("goal");
    layers.nodes.append(shape);
  }
  root.replaceChildren(layers.edges, layers.nodes);
  root.setAttribute("height", String(Math.max(rows * ROW + NODE_H, deepestStack) + MARGIN));
  const top = nodes.find((n) => n.parent === null || n.parent === undefined);
  return { drawn: nodes.filter((n) => pos.has(n.id)).length, rootX: top && pos.has(top.id) ? centre(pos.get(top.id)).x : 0 };
}

function edgeShape(edge, a, b, chosen) {
  const y0 = a.y + NODE_H;
  const mid = (y0 + b.y) / 2;
  const labelY = b.y - 20;
  return svg("g", { class: `plan-edge${chosen ? " on-path" : ""}${edge.source === "grammar" ? " grammar" : ""}`,
    "data-edge": `${edge.parent}-${edge.child}`, "data-on-path": String(chosen) },
  svg("path", { d: `M${a.x},${y0} C${a.x},${mid} ${b.x},${mid} ${b.x},${b.y}` }),
  svg("text", { x: b.x, y: labelY - 11, class: "edge-text", text: clip(edge.text, 24) }),
  svg("text", { x: b.x, y: labelY, class: "edge-numbers", text: `P ${fmt(edge.probability)} S ${fmt(edge.score)}` }),
  svg("title", { text: `${edge.text}\nP(e|n) ${fmt(edge.probability, 3)}, S ${fmt(edge.score, 3)}, ${edge.source}` }));
}

function nodeShape(node, c, chosen, onSelect) {
  const kind = node.terminal ? " terminal" : node.dead_end ? " dead-end" : "";
  const flag = node.terminal ? " done" : node.dead_end ? " dead end" : "";
  const group = svg("g", { class: `plan-node${chosen ? " on-path" : ""}${kind}`, "data-testid": "plan-node",
    "data-node-id": node.id, "data-on-path": String(chosen), tabindex: 0, role: "button" },
  svg("rect", { x: c.x - NODE_W / 2, y: c.y, width: NODE_W, height: NODE_H, rx: 6 }),
  svg("text", { x: c.x, y: c.y + 17, class: "node-title", text: `n${node.id}${flag}${node.rank === null || node.rank === undefined ? "" : ` #${node.rank}`}` }),
  svg("text", { x: c.x, y: c.y + 34, class: "node-numbers", text: `V ${fmt(node.value)} Q ${fmt(node.q)} N ${node.visits}` }),
  svg("title", { text: node.scene }));
  const select = () => onSelect(node);
  group.addEventListener("click", select);
  group.addEventListener("keydown", (event) => {
    if (event.key === "Enter" || event.key === " ") select();
  });
  return group;
}

/** A parent's rejected proposals: a dashed link and one line each, most probable first. */
function stackShape(stack, a, c) {
  const sorted = [...stack].sort((x, y) => y.probability - x.probability);
  return svg("g", { class: "plan-rejected-stack", "data-parent": stack[0].parent },
    svg("path", { class: "rejected-link", d: `M${a.x},${a.y + NODE_H} L${c.x},${c.y}` }),
    svg("rect", { x: c.x - NODE_W / 2, y: c.y, width: NODE_W, height: stack.length * LINE + 6, rx: 4 }),
    sorted.map((proposal, i) => svg("g", { class: "plan-rejected", "data-testid": "plan-rejected",
      "data-parent": proposal.parent },
    svg("text", { x: c.x, y: c.y + 14 + i * LINE, text: `✗ ${clip(proposal.text, 16)} P ${fmt(proposal.probability)}` }),
    svg("title", { text: `${proposal.text} (P ${fmt(proposal.probability, 3)}): ${proposal.reason}` }))));
}

/** Mark an edge of the drawing: "done", "active", "abandoned" or "replanned". */
export function markEdge(root, parent, child, state) {
  const edge = root.querySelector(`[data-edge="${parent}-${child}"]`);
  if (edge) edge.classList.add(state);
}

export function markNode(root, id, state) {
  const node = root.querySelector(`[data-testid="plan-node"][data-node-id="${id}"]`);
  if (node) node.classList.add(state);
}

export function clearMarks(root) {
  for (const item of root.querySelectorAll(".done, .active, .abandoned, .replanned")) {
    item.classList.remove("done", "active", "abandoned", "replanned");
  }
}

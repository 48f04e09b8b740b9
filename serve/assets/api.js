// The server's endpoints (docs/serve.md), and a helper that keeps one
// request of a kind in flight and sends only the latest settings after it:
// a slider drag asks for as many answers as the server can give, no more.

// Off loopback the server needs the token it printed in the page's URL
// (docs/serve.md#who-may-drive-it): every request carries it.
const token = new URLSearchParams(window.location.search).get("token");
const auth = token ? { Authorization: `Bearer ${token}` } : {};

export async function scenarios() {
  const r = await fetch("/api/scenarios", { headers: auth });
  if (!r.ok) throw new Error(`the scenario list failed: HTTP ${r.status}`);
  return r.json();
}

export async function post(scenario, what, body) {
  const r = await fetch(`/api/scenarios/${encodeURIComponent(scenario)}/${what}`, {
    method: "POST",
    headers: { "Content-Type": "application/json", ...auth },
    body: JSON.stringify(body),
  });
  let data;
  try {
    data = await r.json();
  } catch {
    throw new Error(`HTTP ${r.status}: the answer is not JSON`);
  }
  if (!r.ok) throw new Error(data.error || `HTTP ${r.status}`);
  return data;
}

// `latest(fn)` returns `ask(args)`: calls `fn(args)` now if nothing is in
// flight, else remembers `args` (dropping older ones) and calls with them
// when the current call ends. `fn` returns a promise.
export function latest(fn) {
  let busy = false;
  let pending = null;
  const run = async (args) => {
    busy = true;
    try {
      await fn(args);
    } finally {
      busy = false;
      if (pending !== null) {
        const next = pending;
        pending = null;
        run(next);
      }
    }
  };
  return (args) => {
    if (busy) pending = args;
    else run(args);
  };
}

// Shows `message` in the element `id` (an error line), or clears it.
export function status(id, message) {
  const e = document.getElementById(id);
  e.textContent = message || "";
  e.hidden = !message;
}

// What every view shares: its scenario selector, the latest-only request
// of its `fetch(body)`, and a first `load()` when its tab is first shown.
export class View {
  constructor(select, byName) {
    this.select = select;
    this.byName = byName;
    this.started = false;
    this.ask = latest((body) => this.fetch(body));
    select.addEventListener("change", () => this.load());
  }

  start() {
    if (!this.started) {
      this.started = true;
      this.load();
    }
  }

  // The chosen scenario's summary (`GET /api/scenarios`), kept as `info`.
  scenario() {
    this.info = this.byName(this.select.value);
    return this.info;
  }
}

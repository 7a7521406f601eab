// Live rendering: the newest scene always wins. An edit waits `debounceMs` for the next one;
// a render in flight is cancelled (AbortController) when a newer scene is sent, and every
// answer is checked against the serial of the newest request, so a stale frame never replaces
// a newer one. While dragging, scenes are sent as fast as the server answers: one in flight,
// the newest waiting behind it.

export class LiveRenderer {
  constructor({ onFrame, onProblem, onFailure, onState, debounceMs = 120 }) {
    this.onFrame = onFrame;
    this.onProblem = onProblem;
    this.onFailure = onFailure;
    this.onState = onState;
    this.debounceMs = debounceMs;
    this.serial = 0;
    this.controller = null;
    this.timer = null;
    this.waiting = null; // the newest scene held back while dragging
    this.inFlight = false;
    this.timerPending = false;
  }

  // An edit: render `text` once edits pause.
  schedule(text) {
    clearTimeout(this.timer);
    this.waiting = null;
    this.timerPending = true;
    this.onState("pending");
    this.timer = setTimeout(() => {
      this.timerPending = false;
      this.send(text);
    }, this.debounceMs);
  }

  // A drag step: render now if nothing is in flight, else right after it (newest only).
  follow(text) {
    clearTimeout(this.timer);
    this.timerPending = false;
    if (this.inFlight) {
      this.waiting = text;
      this.onState("pending");
    } else {
      this.send(text);
    }
  }

  async send(text) {
    if (this.controller) this.controller.abort();
    const controller = new AbortController();
    this.controller = controller;
    const serial = (this.serial += 1);
    this.inFlight = true;
    this.onState("rendering");
    const started = performance.now();
    try {
      const answer = await fetch("/v1/render", {
        method: "POST",
        headers: { "Content-Type": "application/json", Accept: "image/png" },
        body: text,
        signal: controller.signal,
      });
      const body = answer.ok ? await answer.blob() : await answer.text();
      if (serial !== this.serial) return; // a newer request was sent meanwhile
      const elapsed = performance.now() - started;
      if (answer.ok) {
        this.onFrame({ blob: body, headers: answer.headers, text, elapsedMs: elapsed });
      } else {
        let problem = null;
        try {
          problem = JSON.parse(body);
        } catch (ignored) {
          // not a problem document
        }
        this.onProblem({ status: answer.status, problem, body, text });
      }
    } catch (error) {
      if (error.name === "AbortError" || serial !== this.serial) return;
      this.onFailure(error);
    } finally {
      if (serial === this.serial) {
        this.inFlight = false;
        this.controller = null;
        if (this.waiting !== null) {
          const next = this.waiting;
          this.waiting = null;
          this.send(next);
        } else if (!this.timerPending) {
          this.onState("idle");
        }
      }
    }
  }
}

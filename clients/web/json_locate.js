// Where in a JSON text each value is, by JSON Pointer: what lets a problem document's
// `pointer` highlight the text it names. A small scanner of RFC 8259 text that records the
// span of every value (and of a member's key too, from the key to the end of its value).

export function locateAll(text) {
  const spans = new Map();
  let i = 0;
  const space = () => {
    while (i < text.length && " \t\r\n".includes(text[i])) i += 1;
  };
  const string = () => {
    const start = i;
    i += 1;
    while (i < text.length && text[i] !== '"') i += text[i] === "\\" ? 2 : 1;
    i += 1;
    return JSON.parse(text.slice(start, i));
  };
  const value = (pointer, memberStart) => {
    space();
    const start = i;
    const c = text[i];
    if (c === "{") {
      i += 1;
      space();
      if (text[i] === "}") i += 1;
      else {
        for (;;) {
          space();
          const keyStart = i;
          const key = string();
          space();
          i += 1; // ':'
          value(pointer + "/" + key.replace(/~/g, "~0").replace(/\//g, "~1"), keyStart);
          space();
          if (text[i] === ",") i += 1;
          else {
            i += 1;
            break;
          }
        }
      }
    } else if (c === "[") {
      i += 1;
      space();
      if (text[i] === "]") i += 1;
      else {
        for (let index = 0; ; index += 1) {
          value(pointer + "/" + index);
          space();
          if (text[i] === ",") i += 1;
          else {
            i += 1;
            break;
          }
        }
      }
    } else if (c === '"') {
      string();
    } else {
      while (i < text.length && !",]} \t\r\n".includes(text[i])) i += 1;
    }
    spans.set(pointer, { start: memberStart ?? start, end: i });
    if (i <= start) throw new Error("not JSON");
  };
  try {
    value("");
  } catch (ignored) {
    // Text that is not JSON: what was found so far.
  }
  return spans;
}

// The span of `pointer`, or of its nearest ancestor present (a missing field's pointer names
// where it would be).
export function locate(text, pointer) {
  const spans = locateAll(text);
  let at = pointer;
  for (;;) {
    if (spans.has(at)) return { ...spans.get(at), pointer: at };
    if (at === "") return undefined;
    at = at.slice(0, at.lastIndexOf("/"));
  }
}

// Independent check of a live `manyeyes bridge` (or `demo --bridge`) with Foxglove's own
// ws-protocol client (@foxglove/ws-protocol), not our code: it connects as Foxglove Studio
// would, subscribes, validates every foxglove.* message against @foxglove/schemas' JSON
// schemas (ajv), decodes the first message of each raw channel with its advertised OMG IDL
// (@foxglove/omgidl-*), and counts what arrives until the server closes the connection.
//   node ws-client.mjs URL [--connect-within S] [--skip-raw REGEX] [--only REGEX] [--json OUT]
// --connect-within: how long the server may take to start listening (retried meanwhile).
// Exit 0 with a JSON summary; 1 with the reason.
import wsProtocol from "@foxglove/ws-protocol";
import foxgloveSchemas from "@foxglove/schemas/jsonschema.js";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import Ajv from "ajv";
import WebSocket from "ws";
import { writeFile } from "node:fs/promises";

const { FoxgloveClient } = wsProtocol;

const args = process.argv.slice(2);
const url = args[0];
const opt = (name, dflt) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : dflt;
};
if (!url) {
  console.error("usage: node ws-client.mjs URL [--connect-within S] [--skip-raw REGEX] [--json OUT]");
  process.exit(2);
}
const connectWithinS = Number(opt("--connect-within", "120"));
const skipRaw = new RegExp(opt("--skip-raw", "^$"));
const only = new RegExp(opt("--only", ".*"));
const out = opt("--json", "");

const ajv = new Ajv({ strict: false, allErrors: false });
const validators = {};
for (const [name, schema] of Object.entries(foxgloveSchemas)) validators[`foxglove.${name}`] = ajv.compile(schema);

const summary = { url, server: null, channels: {}, errors: [], status: [] };
const bySub = new Map();
const decoders = new Map();
const textDecoder = new TextDecoder();

let onClosed;
const closed = new Promise((resolve) => (onClosed = resolve));
// every handler of one connection attempt (a refused attempt's close and error are its own)
function handlers(client, ws) {
  let opened = false;
  client.on("open", () => {
    opened = true;
    summary.subprotocol = ws.protocol;
  });
  client.on("close", () => {
    if (opened) onClosed();
  });
  client.on("serverInfo", (info) => (summary.server = info));
  client.on("status", (s) => summary.status.push(s));
  client.on("error", (e) => {
    if (opened) summary.errors.push(String(e?.message ?? e));
  });
  client.on("advertise", (channels) => {
    for (const ch of channels) {
      const c = {
        id: ch.id,
        encoding: ch.encoding,
        schemaName: ch.schemaName,
        schemaEncoding: ch.schemaEncoding,
        subscribed: false,
        messages: 0,
        bytes: 0,
        invalid: 0,
        first_invalid: null,
        first_ms: null,
        last_ms: null,
        sample: null,
      };
      summary.channels[ch.topic] = c;
      if (ch.encoding === "cdr") {
        try {
          decoders.set(ch.id, new MessageReader(ch.schemaName, parseIDL(ch.schema)));
        } catch (e) {
          summary.errors.push(`${ch.topic}: its omgidl schema does not parse: ${e.message}`);
        }
        if (skipRaw.test(ch.topic)) continue;
      }
      if (!only.test(ch.topic)) continue;
      c.subscribed = true;
      bySub.set(client.subscribe(ch.id), [ch.topic, ch]);
    }
  });
  client.on("message", ({ subscriptionId, data }) => {
    const entry = bySub.get(subscriptionId);
    if (!entry) return summary.errors.push(`a message for unknown subscription ${subscriptionId}`);
    const [topic, ch] = entry;
    const c = summary.channels[topic];
    const now = Date.now();
    c.messages++;
    c.bytes += data.byteLength;
    c.first_ms ??= now;
    c.last_ms = now;
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    if (ch.encoding === "json") {
      let msg;
      try {
        msg = JSON.parse(textDecoder.decode(bytes));
      } catch (e) {
        c.invalid++;
        c.first_invalid ??= `not JSON: ${e.message}`;
        return;
      }
      const validate = validators[ch.schemaName];
      if (!validate) {
        c.invalid++;
        c.first_invalid ??= `no @foxglove/schemas definition named ${ch.schemaName}`;
      } else if (!validate(msg)) {
        c.invalid++;
        c.first_invalid ??= ajv.errorsText(validate.errors);
      }
      // a few figures a correct message carries
      if (ch.schemaName === "foxglove.SceneUpdate") {
        c.max_cubes = Math.max(c.max_cubes ?? 0, ...msg.entities.map((e) => e.cubes.length));
        c.max_cylinders = Math.max(c.max_cylinders ?? 0, ...msg.entities.map((e) => e.cylinders.length));
        c.max_spheres = Math.max(c.max_spheres ?? 0, ...msg.entities.map((e) => e.spheres.length));
      } else if (ch.schemaName === "foxglove.FrameTransforms") {
        c.frames = [...new Set([...(c.frames ?? []), ...msg.transforms.map((t) => t.child_frame_id)])].sort();
      } else if (ch.schemaName === "foxglove.CompressedImage" || ch.schemaName === "foxglove.RawImage") {
        c.image_bytes = Buffer.from(msg.data, "base64").length;
        c.frame_id = msg.frame_id;
        if (msg.width) c.size = [msg.width, msg.height];
        if (ch.schemaName === "foxglove.CompressedImage" && !(c.image_bytes > 2 && Buffer.from(msg.data, "base64")[0] === 0xff))
          c.first_invalid ??= "the JPEG data does not start with 0xFF";
      } else if (ch.schemaName === "foxglove.CameraCalibration") {
        c.size = [msg.width, msg.height];
        c.fx = msg.K[0];
      }
    } else if (ch.encoding === "cdr" && c.sample === null) {
      try {
        const msg = decoders.get(ch.id).readMessage(bytes);
        c.sample = Object.keys(msg).slice(0, 6);
      } catch (e) {
        c.invalid++;
        c.first_invalid ??= `does not decode with its omgidl schema: ${e.message}`;
      }
    }
  });
}

// The FoxgloveClient is given a socket that is still connecting, and every handler is set
// before it opens: the server's first messages (serverInfo, advertise) can come in the same
// read as the handshake's answer, and are dispatched at once.
function connectOnce(setup) {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
    const c = new FoxgloveClient({ ws });
    setup(c, ws);
    let opened = false;
    c.on("open", () => {
      opened = true;
      resolve([c, ws]);
    });
    c.on("error", (e) => {
      if (!opened) reject(e);
    });
    c.on("close", () => {
      if (!opened) reject(new Error("closed before it opened"));
    });
  });
}

const t0 = Date.now();
let client, ws;
for (;;) {
  try {
    [client, ws] = await connectOnce(handlers);
    break;
  } catch (e) {
    if (Date.now() - t0 > connectWithinS * 1000) {
      console.error(`the server at ${url} did not accept a connection within ${connectWithinS} s: ${e?.message ?? e}`);
      process.exit(1);
    }
    await new Promise((r) => setTimeout(r, 200));
  }
}
await closed;
for (const c of Object.values(summary.channels))
  c.rate_hz = c.messages > 1 ? ((c.messages - 1) * 1000) / (c.last_ms - c.first_ms) : 0;
summary.connected_ms = Date.now() - t0;
const text = JSON.stringify(summary, null, 1);
if (out) await writeFile(out, text);
else console.log(text);
process.exit(0);

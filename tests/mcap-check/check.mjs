// Independent check of a manyeyes recording, with Foxglove's MCAP reader (@mcap/core, the
// library Foxglove Studio uses) and its OMG IDL parser and CDR decoder, none of them our code.
// Every message is decoded with the IDL text embedded as its channel's schema; a JSON channel
// of a Foxglove schema (`manyeyes export --foxglove`) is validated against that schema's
// definition in @foxglove/schemas (with ajv), as Foxglove Studio would read it.
//   node check.mjs FILE [--json OUT]
// Exit 0 and a JSON summary on stdout; exit 1 with the reason otherwise.
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import foxgloveSchemas from "@foxglove/schemas/jsonschema.js";
import Ajv from "ajv";
import { open, readFile, writeFile } from "node:fs/promises";

const [file, flag, out] = process.argv.slice(2);
if (!file) {
  console.error("usage: node check.mjs FILE [--json OUT]");
  process.exit(2);
}

const decompressHandlers = await loadDecompressHandlers();
const fh = await open(file, "r");
const size = (await fh.stat()).size;
const readable = {
  size: async () => BigInt(size),
  read: async (offset, length) => {
    const buf = new Uint8Array(Number(length));
    await fh.read(buf, 0, Number(length), Number(offset));
    return buf;
  },
};
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const decoders = new Map();
const ajv = new Ajv({ strict: false });
const topics = {};
for (const [id, channel] of reader.channelsById) {
  const schema = reader.schemasById.get(channel.schemaId);
  if (!schema) throw new Error(`channel ${channel.topic}: no schema`);
  topics[channel.topic] = { type: schema.name, messages: 0, metadata: Object.fromEntries(channel.metadata) };
  if (schema.encoding === "jsonschema" && channel.messageEncoding === "json") {
    const definition = schema.name.startsWith("foxglove.") ? foxgloveSchemas[schema.name.slice(9)] : undefined;
    if (!definition) throw new Error(`channel ${channel.topic}: ${schema.name} is not a schema of @foxglove/schemas`);
    const validate = ajv.compile(definition);
    decoders.set(id, {
      readMessage: (data) => {
        const msg = JSON.parse(new TextDecoder().decode(data));
        if (!validate(msg)) throw new Error(`${channel.topic}: not a valid ${schema.name}: ${ajv.errorsText(validate.errors)}`);
        return msg;
      },
    });
    topics[channel.topic].encoding = "json";
    continue;
  }
  if (schema.encoding !== "omgidl") throw new Error(`channel ${channel.topic}: schema encoding ${schema.encoding}`);
  if (channel.messageEncoding !== "cdr") throw new Error(`channel ${channel.topic}: message encoding ${channel.messageEncoding}`);
  const definitions = parseIDL(new TextDecoder().decode(schema.data));
  decoders.set(id, new MessageReader(schema.name, definitions));
}
let messages = 0;
for await (const m of reader.readMessages()) {
  const channel = reader.channelsById.get(m.channelId);
  const msg = decoders.get(m.channelId).readMessage(m.data);
  const t = topics[channel.topic];
  // a few semantic checks that only a correct decode passes
  if (t.type === "CameraFrame" && msg.pixels.length !== msg.width * msg.height)
    throw new Error(`${channel.topic}: ${msg.pixels.length} pixels for ${msg.width}x${msg.height}`);
  if (t.type === "foxglove.SceneUpdate") t.max_cubes = Math.max(t.max_cubes ?? 0, ...msg.entities.map((e) => e.cubes.length));
  if (t.type === "foxglove.CompressedImage" && Buffer.from(msg.data, "base64")[0] !== 0xff)
    throw new Error(`${channel.topic}: its JPEG data does not start with 0xFF`);
  if (t.type === "AlterCommand" && Math.max(Math.abs(msg.dx_m), Math.abs(msg.dy_m), Math.abs(msg.dz_m)) > 0.05)
    throw new Error(`${channel.topic}: implausible Alter ${JSON.stringify(msg)}`);
  if (t.messages === 0) t.first = JSON.parse(JSON.stringify(msg, (k, v) => (typeof v === "bigint" ? v.toString() : ArrayBuffer.isView(v) ? `[${v.length} values]` : typeof v === "string" && v.length > 200 ? `[${v.length} characters]` : v)));
  t.messages++;
  messages++;
}
// and once more front to back with the streaming reader, which checks every CRC
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(new Uint8Array(await readFile(file)));
let streamed = 0;
for (let r; (r = stream.nextRecord()); ) if (r.type === "Message") streamed++;
if (!stream.done()) throw new Error("the streaming reader did not reach the end of the file");
if (streamed !== messages) throw new Error(`streaming reader saw ${streamed} messages, indexed reader ${messages}`);
const summary = { file, messages, statistics_messages: Number(reader.statistics?.messageCount ?? -1), topics };
const text = JSON.stringify(summary, null, 2);
if (flag === "--json" && out) await writeFile(out, text);
console.log(text);

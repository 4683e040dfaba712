// Run a compiled Foxglove user script over decoded bag messages (decode_bag.mjs output), as Foxglove feeds it:
// one event per message of its inputs in log-time order, receiveTime = the log time. Prints its outputs as JSON.
import { readFile } from "node:fs/promises";
import { pathToFileURL } from "node:url";

const [compiled, decodedPath] = process.argv.slice(2);
const script = await import(pathToFileURL(compiled).href);
const decoded = JSON.parse(await readFile(decodedPath, "utf8"));
const events = [];
for (const topic of script.inputs) {
  for (const m of decoded.messages[topic] ?? []) {
    events.push({ topic, logTime: m.logTime, message: m.message });
  }
}
events.sort((a, b) => a.logTime - b.logTime);
const outputs = [];
for (const e of events) {
  const receiveTime = { sec: Math.floor(e.logTime / 1e9), nsec: e.logTime % 1e9 };
  const value = script.default({ topic: e.topic, receiveTime, message: e.message });
  if (value !== undefined) {
    outputs.push({ logTime: e.logTime, value });
  }
}
process.stdout.write(JSON.stringify({ output: script.output, inputs: script.inputs, outputs }));

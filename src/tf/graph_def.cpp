#include "cnnsvo/tf/graph_def.hpp"

#include "cnnsvo/error.hpp"
#include "cnnsvo/tf/protobuf_wire.hpp"

namespace cnnsvo::tf {

namespace {
// The AttrValue of attribute `key` among a NodeDef's attr map entries {key = 1, value = 2}.
std::string_view findAttr(const std::vector<std::string_view>& entries, std::string_view key,
                          const std::string& source) {
  for (const auto entry : entries) {
    WireReader reader(entry, source);
    WireField f;
    std::string_view k, v;
    while (reader.next(f)) {
      if (f.number == 1) k = f.bytes;
      if (f.number == 2) v = f.bytes;
    }
    if (k == key) return v;
  }
  return {};
}

// AttrValue.tensor (field 8), or an empty view.
std::string_view attrTensor(std::string_view attr_value, const std::string& source) {
  WireReader reader(attr_value, source);
  WireField f;
  while (reader.next(f))
    if (f.number == 8 && f.type == WireType::Bytes) return f.bytes;
  return {};
}
}  // namespace

GraphContents parseGraphDef(std::string_view graph_def, const std::string& source) {
  GraphContents contents;
  WireReader graph(graph_def, source + ": GraphDef");
  WireField f;
  while (graph.next(f)) {
    if (f.number != 1) continue;  // library, versions
    expectWireType(f, WireType::Bytes, graph.source());
    GraphNode node;
    std::vector<std::string_view> attrs;
    WireReader reader(f.bytes, source + ": NodeDef");
    WireField g;
    while (reader.next(g)) {
      if (g.number == 1) node.name = std::string(g.bytes);
      else if (g.number == 2) node.op = std::string(g.bytes);
      else if (g.number == 5) attrs.push_back(g.bytes);
    }
    if (node.op == "Const") {
      const std::string where = source + ": node " + node.name;
      const std::string_view tensor = attrTensor(findAttr(attrs, "value", where), where);
      if (tensor.empty() && findAttr(attrs, "value", where).empty())
        throw InputError(source, node.name, "a Const node with a \"value\" tensor attribute");
      contents.constants.push_back(parseTensorProto(tensor, node.name, source));
    }
    contents.nodes.push_back(std::move(node));
  }
  // Every byte string without field 1 parses as a GraphDef of no nodes (an empty file, say):
  // listed as "0 tensors" it would pass for a model that holds nothing.
  if (contents.nodes.empty())
    throw InputError(source, "GraphDef", "a graph with at least one node (it has none" +
                                             std::string(graph_def.empty() ? ": the graph is empty)" : ")"));
  return contents;
}

std::vector<std::string_view> savedModelGraphs(std::string_view saved_model,
                                               const std::string& source) {
  std::vector<std::string_view> graphs;
  WireReader model(saved_model, source + ": SavedModel");
  WireField f;
  while (model.next(f)) {
    if (f.number != 2) continue;
    expectWireType(f, WireType::Bytes, model.source());
    WireReader meta(f.bytes, source + ": MetaGraphDef");
    WireField g;
    while (meta.next(g))
      if (g.number == 2 && g.type == WireType::Bytes) graphs.push_back(g.bytes);
  }
  if (graphs.empty())
    throw InputError(source, "meta_graphs", "a SavedModel with at least one MetaGraphDef and its graph_def");
  return graphs;
}

}  // namespace cnnsvo::tf

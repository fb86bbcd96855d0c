#pragma once
// The constants of a TensorFlow graph: a frozen GraphDef (.pb: GraphDef {repeated NodeDef node
// = 1}, NodeDef {name = 1, op = 2, attr = 5: map<string, AttrValue>}, the value of a Const
// node in attr "value" as AttrValue.tensor = 8) and a SavedModel's saved_model.pb (SavedModel
// {meta_graphs = 2: MetaGraphDef {graph_def = 2}}).
#include <string>
#include <string_view>
#include <vector>

#include "cnnsvo/tf/tensor.hpp"

namespace cnnsvo::tf {

struct GraphNode {
  std::string name, op;
};

struct GraphContents {
  std::vector<GraphNode> nodes;     // every node, in file order
  std::vector<Tensor> constants;    // the Const nodes' values, in file order
};

// Parses a GraphDef message; `source` names the file for errors (a malformed message, a Const
// node without a tensor value, a graph of no nodes).
GraphContents parseGraphDef(std::string_view graph_def, const std::string& source);

// The GraphDef messages of every MetaGraphDef in a SavedModel message (at least one, else
// InputError naming `source`).
std::vector<std::string_view> savedModelGraphs(std::string_view saved_model, const std::string& source);

}  // namespace cnnsvo::tf

#pragma once
// From the authors' TensorFlow files to the weights the network reads: keep the tensors named
// model/(encoder|decoder)/Conv(_N)?/(weights|biases) (optimizer slots such as .../weights/Adam
// and everything else are skipped), convert them to float, and check that exactly the 162
// tensors of the monodepth ResNet50 are there with their HWIO shapes.
#include <string>

#include "cnnsvo/depth/network_weights.hpp"
#include "cnnsvo/tf/model_files.hpp"

namespace cnnsvo::tf {

// Whether a tensor name is one of the network's convolution variables.
bool isMonodepthConvTensor(const std::string& name);

// The network's weights from `files`; InputError naming the input and the tensor for a
// missing, mis-shaped or non-float tensor (or one that appears twice: the first, a checkpoint
// variable, wins over a graph constant of the same name).
depth::NetworkWeights monodepthWeights(const ModelFiles& files);

}  // namespace cnnsvo::tf

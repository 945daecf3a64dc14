#pragma once
// `mssplace infer --model image | semantic`: the MSSPlace image branch (ResNet18 conv1..layer3,
// lateral 1x1 conv, GeM, cameras summed) on images_<cam> float32 [B, 3, H, W], and the
// semantic branch (the same on one channel) on masks_<cam> float32 [B, 1, H, W].
// Weights in OPR names (backbone.resnet_fe.0.weight, ..., backbone.fh_conv1x1.4.weight, head.p).
// Output final_descriptor float32 [B, 256].
#include <mssplace/models/image_branch.hpp>

#include "mssplace_app/infer/branches.hpp"

namespace mssplace::cli {

/// An image-branch Model (ImageModel, SemanticModel) on the cameras "<prefix><cam>" [B, channels, H, W].
template <class Model>
io::SafeTensors infer_image_branch(const io::SafeTensors& weights, const io::SafeTensors& inputs,
                                   const std::string& prefix, index_t channels) {
  InferInputs in(inputs);
  Context<float> ctx(Mode::eval);
  NoGradGuard<float> ng(ctx);
  index_t batch = -1;
  auto cams = camera_images(ctx, inputs, in, prefix, channels, batch);
  in.finish();
  Rng rng(0);
  Model model(rng);
  load_weights(model, weights);
  return descriptor_output(model.forward(ctx, cams), batch);
}

}  // namespace mssplace::cli

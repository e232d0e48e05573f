// Writing a tinygltf model to disk, shared by the walk's and the character's exports: .glb (one
// file) or .gltf with its buffer in a .bin beside it, each written atomically.
#ifndef STRIDE_ENGINE_SRC_GLTF_WRITE_H_
#define STRIDE_ENGINE_SRC_GLTF_WRITE_H_

#include <string>

namespace tinygltf {
class Model;
}

namespace stride {

// `m` holds one buffer (its bytes are moved out for a .gltf). The name's extension, in any case,
// says which; anything else is an error.
bool WriteGltfFile(tinygltf::Model* m, const std::string& filename, std::string* error);

}  // namespace stride

#endif  // STRIDE_ENGINE_SRC_GLTF_WRITE_H_

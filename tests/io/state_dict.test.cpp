#include <doctest/doctest.h>

#include <mssplace/io/state_dict.hpp>
#include <string>

#include "support/testing.hpp"

using namespace mssplace;

namespace {
// A visitable toy module shaped like conv + bn + a nested block.
template <class T>
struct Bn {
  Param<T> weight{Shape{4}}, bias{Shape{4}};
  Param<T> running_mean = Param<T>::buffer(Shape{4}), running_var = Param<T>::buffer(Shape{4});
  Param<T> num_batches_tracked = Param<T>::buffer(Shape{});
  template <class V>
  void visit_parameters(V& v) {
    v("weight", weight);
    v("bias", bias);
    v("running_mean", running_mean);
    v("running_var", running_var);
    v("num_batches_tracked", num_batches_tracked);
  }
};
template <class T>
struct Toy {
  Param<T> conv{Shape{4, 3, 1, 1}};
  Bn<T> bn;
  Param<T> p{Shape{1}};
  template <class V>
  void visit_parameters(V& v) {
    v("0.weight", conv);
    visit_child(v, "1", bn);
    v("p", p);
  }
};
template <class T>
void fill(Toy<T>& m, std::uint64_t seed) {
  Rng rng(seed);
  auto f = [&](std::string_view, auto& p) {
    for (index_t i = 0; i < p.value.numel(); ++i) p.value[i] = static_cast<T>(rng.uniform(-1, 1));
  };
  visit_parameters(m, f);
}
std::string load_error(Toy<float>& m, const io::SafeTensors& st, io::StateDictOptions o = {}) {
  try {
    io::load_state_dict(m, st, o);
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}
bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
}  // namespace

TEST_SUITE("io") {
  TEST_CASE("state dict names, round trip and prefixes") {
    Toy<float> a, b;
    fill(a, 1);
    fill(b, 2);
    auto st = io::state_dict(a);
    std::vector<std::string> keys;
    for (const auto& [k, e] : st.tensors) keys.push_back(k);
    CHECK(keys == std::vector<std::string>{"0.weight", "1.bias", "1.num_batches_tracked", "1.running_mean",
                                             "1.running_var", "1.weight", "p"});
    io::load_state_dict(b, io::SafeTensors::parse(st.serialize()));
    st.tensors.erase("1.num_batches_tracked");  // absent is fine too
    io::load_state_dict(b, st);
    CHECK(b.conv.value.to_vector() == a.conv.value.to_vector());
    CHECK(b.bn.running_var.value.to_vector() == a.bn.running_var.value.to_vector());
    CHECK(b.p.value[0] == a.p.value[0]);

    // a late-fusion style file: two modules under prefixes in one file
    io::SafeTensors both;
    io::add_state_dict(both, a, "image_module.");
    Toy<float> c;
    fill(c, 3);
    io::add_state_dict(both, c, "semantic_module.");
    Toy<float> a2, c2;
    io::load_state_dict(a2, both, {.prefix = "image_module."});
    io::load_state_dict(c2, both, {.prefix = "semantic_module."});
    CHECK(a2.bn.weight.value.to_vector() == a.bn.weight.value.to_vector());
    CHECK(c2.bn.weight.value.to_vector() == c.bn.weight.value.to_vector());
    CHECK_THROWS_AS(io::add_state_dict(both, a, "image_module."), ValueError);  // duplicate names
  }

  TEST_CASE("F64 files load into float modules and num_batches_tracked is ignored") {
    Toy<double> d;
    fill(d, 4);
    auto st = io::state_dict(d);
    st.put<std::int64_t>("1.num_batches_tracked", Shape{}, {42});  // PyTorch's I64 scalar
    Toy<float> f;
    io::load_state_dict(f, st);
    CHECK(f.conv.value[5] == static_cast<float>(d.conv.value[5]));
    // loaded in place: a tensor sharing the Param's storage sees the values
    Tensor<float> alias = f.p.value;
    Toy<float> zero;
    st.tensors.at("p") = io::state_dict(zero).at("p");
    io::load_state_dict(f, st);
    CHECK(alias[0] == 0.0f);
  }

  TEST_CASE("a bad state dict reports every missing, unexpected and mismatched key at once") {
    Toy<float> a;
    fill(a, 5);
    auto st = io::state_dict(a);
    st.tensors.erase("1.running_mean");
    st.tensors.erase("p");
    st.put("1.extra", Tensor<float>(Shape{2}));
    st.put("fc.weight", Tensor<float>(Shape{2, 2}));
    st.put("0.weight", Tensor<float>(Shape{4, 1, 1, 1}));          // wrong shape
    st.put<std::int32_t>("1.bias", Shape{4}, {1, 2, 3, 4});         // wrong dtype
    Toy<float> b;
    const auto before = b.bn.weight.value.to_vector();
    fill(b, 6);
    const auto filled = b.bn.weight.value.to_vector();
    auto msg = load_error(b, st);
    CHECK(has(msg, "2 missing keys: 1.running_mean, p"));
    CHECK(has(msg, "2 unexpected keys: 1.extra, fc.weight"));
    CHECK(has(msg, "0.weight has shape [4, 1, 1, 1], expected [4, 3, 1, 1]"));
    CHECK(has(msg, "1.bias has dtype I32, expected F32 or F64"));
    CHECK(b.bn.weight.value.to_vector() == filled);  // nothing modified on error

    // the relaxed options used to initialise a trunk from ImageNet weights
    auto r = io::check_state_dict(b, st);
    CHECK(r.missing.size() == 2);
    CHECK(r.unexpected.size() == 2);
    CHECK(r.mismatched.size() == 2);
    st.tensors.erase("0.weight");
    st.tensors.erase("1.bias");
    auto msg2 = load_error(b, st, {.allow_unexpected = true, .allow_missing = true});
    CHECK(msg2.empty());
    CHECK(b.bn.weight.value.to_vector() == a.bn.weight.value.to_vector());
    CHECK(b.p.value.to_vector() != a.p.value.to_vector());  // missing: left untouched
    (void)before;
  }
}

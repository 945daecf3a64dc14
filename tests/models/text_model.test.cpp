#include <doctest/doctest.h>

#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/io/state_dict.hpp>
#include <mssplace/models/text_model.hpp>
#include <mssplace/ops/elementwise.hpp>

#include "support/testing.hpp"

using namespace mssplace;

TEST_SUITE("models") {
  TEST_CASE("text model: PyTorch parameter names and counts") {
    Rng rng(1);
    TextClipBase<float> base(rng);
    TextClipLarge<float> large(rng);
    TextTfidf<float> tfidf(rng);
    CHECK(parameter_count(base) == 393984);
    CHECK(parameter_count(large) == 787456);
    CHECK(parameter_count(tfidf) == 33024);
    std::vector<std::string> names;
    for (auto& [n, p] : named_parameters<float>(base)) names.push_back(n);
    CHECK(names == std::vector<std::string>{"model.fc1.weight", "model.fc1.bias", "model.fc2.weight", "model.fc2.bias"});
    CHECK(base.model.opt.drop == 0.5);
  }
  TEST_CASE("text model equals PyTorch (eval forward and backward, two cameras)") {
    const auto g = testing::golden("text_model");
    Rng rng(0);
    TextTfidf<float> m(rng);
    // The golden file also holds inputs and gradients; every model key must be there.
    const auto rep = io::load_state_dict(m, g, {.allow_unexpected = true});
    CHECK(rep.loaded.size() == 4);
    Context<float> ctx(Mode::eval);
    auto a = ctx.input(g.get<float>("texts_a"), true);
    auto b = ctx.input(g.get<float>("texts_b"), true);
    zero_grad(m);
    std::vector<Var<float>> ps;
    auto out = m.forward(ctx, {a, b});
    CHECK(out.shape() == Shape{3, 128});
    CHECK(testing::max_rel_diff(out.value(), g.get<float>("final_descriptor"), 1e-2) < 1e-4);
    // Parameters bound through ctx.param inside Linear: gradients land in Param::grad.
    ctx.backward(out, g.get<float>("seed"));
    CHECK(testing::max_rel_diff(a.grad(), g.get<float>("grad.texts_a"), 1e-2) < 1e-4);
    CHECK(testing::max_rel_diff(b.grad(), g.get<float>("grad.texts_b"), 1e-2) < 1e-4);
    for (auto& [name, p] : named_parameters<float>(m)) {
      CAPTURE(name);
      CHECK(testing::max_rel_diff(p->grad, g.get<float>("grad." + name), 1e-2) < 1e-4);
    }
    // One camera equals MLP of that camera.
    Context<float> c1(Mode::eval);
    auto one = m.forward(c1, c1.input(g.get<float>("texts_a")));
    auto ref = m.model.forward(c1, c1.input(g.get<float>("texts_a")));
    CHECK(testing::max_rel_diff(one.value(), ref.value()) == 0.0);
  }
  TEST_CASE("text model: train-mode dropout, bad shapes, strict loading") {
    Rng rng(3);
    TextTfidf<float> m(rng);
    auto x = testing::random_tensor_f({4, 128}, 9);
    Context<float> ev(Mode::eval), tr1(Mode::train, 5), tr2(Mode::train, 5);
    auto e = m.forward(ev, ev.input(x));
    auto t1 = m.forward(tr1, tr1.input(x));
    auto t2 = m.forward(tr2, tr2.input(x));
    CHECK(testing::max_rel_diff(t1.value(), t2.value()) == 0.0);  // same seed, same masks
    index_t zeros = 0;
    for (index_t i = 0; i < t1.value().numel(); ++i) zeros += t1.value()[i] == 0.0f;
    CHECK(zeros > 512 / 4);  // p = 0.5 on the output: about half are dropped
    CHECK(zeros < 3 * 512 / 4);
    CHECK(testing::max_rel_diff(t1.value(), e.value()) > 1e-3);
    Context<float> ctx;
    CHECK_THROWS_AS(m.forward(ctx, std::vector<Var<float>>{}), ShapeError);
    CHECK_THROWS_AS(m.forward(ctx, ctx.input(Tensor<float>({2, 64}))), ShapeError);
    CHECK_THROWS_AS(m.forward(ctx, {ctx.input(Tensor<float>({2, 128})), ctx.input(Tensor<float>({3, 128}))}),
                    ShapeError);
    io::SafeTensors st;
    st.put("model.fc1.weight", Tensor<float>({128, 128}));
    CHECK_THROWS_WITH_AS(io::load_state_dict(m, st), doctest::Contains("model.fc2.bias"), IoError);
  }
  TEST_CASE("text model gradients (finite differences, double, train mode with dropout)") {
    Rng rng(4);
    TextModel<6, 4, double> m(rng);
    std::vector<Param<double>*> ps;
    for (auto& [n, p] : named_parameters<double>(m)) ps.push_back(p);
    using V = std::vector<Var<double>>;
    auto r = gradcheck([&](Context<double>& c, const V& v) { return m.forward(c, v); },
                       {testing::random_tensor({3, 6}, 1), testing::random_tensor({3, 6}, 2)}, ps);
    CHECK_MESSAGE(r.ok, r.report);
    CHECK(r.max_rel_error < 1e-6);
  }
}

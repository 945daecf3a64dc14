#pragma once
// Exact PCA of a sparse matrix, equal to scikit-learn's
// PCA(n_components=K, svd_solver="full") on X.toarray() (sklearn 1.2):
//   mean_ = column means; X_c = X - mean_; X_c = U S V^T; svd_flip(u_based):
//   each component's sign makes the largest-|.| entry of its U column positive
//   (first one on ties); components_ = top-K rows of V^T by singular value;
//   explained_variance_ = S^2 / (n - 1); transform(X) = (X - mean_) components_^T.
//
// X is never densified. With m = min(n_samples, n_features) the decomposition
// runs on an m x m symmetric matrix built from the sparse rows:
//   * n_features <= n_samples: covariance route, C = X^T X - n mean mean^T
//     (n_features^2), V = eigenvectors, U = X_c V / S for the sign rule;
//   * n_samples < n_features: Gram route, G = X_c X_c^T (n_samples^2),
//     U = eigenvectors, V = X_c^T U / S.
// Both are exact up to floating point (double); components whose eigenvalue is
// below m * 1e-15 * the largest (the centred data's rank is smaller than K, e.g.
// K = n_samples) are not unique in sklearn either: mssplace sets them to zero
// vectors with zero variance, so their output columns are 0 (documented
// difference: sklearn returns an arbitrary orthonormal completion there).
// Errors (ValueError): K < 1 or K > min(n_samples, n_features) (sklearn's rule),
// fewer than 2 samples, or an m x m matrix above Options::max_dense_bytes.
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/core/tensor.hpp"
#include "mssplace/text/tfidf.hpp"

namespace mssplace::text {

namespace detail {
/// The k largest eigenpairs of the symmetric m x m matrix `sym` (freed on the way), largest first,
/// pairs at or below m * 1e-15 * the top eigenvalue set to zero; false when the solver did not
/// converge. A function template rather than code inside Pca::fit, so that with MSSPLACE_PREBUILT
/// the eigen-solver, the heaviest Eigen code of the umbrella header, is compiled once in
/// mssplace::prebuilt (models/prebuilt.hpp) instead of in every translation unit.
template <class Scalar>
bool top_eigenpairs(Eigen::Matrix<Scalar, -1, -1>& sym, index_t k, Eigen::Matrix<Scalar, -1, 1>& lambda,
                    Eigen::Matrix<Scalar, -1, -1>& vecs) {
  const index_t m = sym.rows();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<Scalar, -1, -1>> es(sym, Eigen::ComputeEigenvectors);
  if (es.info() != Eigen::Success) return false;
  sym.resize(0, 0);
  const auto& ev = es.eigenvalues();  // ascending
  const Scalar top = std::max(ev[m - 1], Scalar(0));
  const Scalar tol = static_cast<Scalar>(m) * Scalar(1e-15) * top;
  for (index_t j = 0; j < k; ++j) {
    lambda[j] = ev[m - 1 - j];
    vecs.col(j) = es.eigenvectors().col(m - 1 - j);
    if (!(lambda[j] > tol) || top <= 0) {
      lambda[j] = 0;
      vecs.col(j).setZero();
    }
  }
  return true;
}
}  // namespace detail

struct PcaOptions {
  double max_dense_bytes = 8.0 * (1 << 30);  ///< cap on the m x m matrix (8 GiB)
};

class Pca {
 public:
  using Options = PcaOptions;
  using Matrix = RowMatrix<double>;

  Pca() = default;
  explicit Pca(Options o) : opts_(o) {}

  bool fitted() const { return components_.rows() > 0; }
  index_t n_components() const { return components_.rows(); }
  index_t n_features() const { return components_.cols(); }
  index_t n_samples() const { return n_samples_; }
  const Eigen::VectorXd& mean() const { return mean_; }
  const Matrix& components() const { return components_; }  ///< [K, n_features]
  const Eigen::VectorXd& explained_variance() const { return var_; }
  const Eigen::VectorXd& explained_variance_ratio() const { return ratio_; }
  const Eigen::VectorXd& singular_values() const { return sv_; }

  /// A fitted PCA from stored parts; validates extents and finiteness.
  static Pca from_parts(Eigen::VectorXd mean, Matrix components, Eigen::VectorXd var, Eigen::VectorXd ratio,
                        Eigen::VectorXd sv, index_t n_samples) {
    const index_t k = components.rows(), v = components.cols();
    MSSPLACE_CHECK(k >= 1 && v >= 1 && mean.size() == v, ValueError, "Pca: components are [", k, ", ", v,
                   "] but mean has ", mean.size(), " entries");
    MSSPLACE_CHECK(var.size() == k && ratio.size() == k && sv.size() == k, ValueError,
                   "Pca: explained_variance/ratio/singular_values need ", k, " entries");
    MSSPLACE_CHECK(mean.allFinite() && components.allFinite() && var.allFinite(), ValueError,
                   "Pca: non-finite values in the stored model");
    Pca p;
    p.mean_ = std::move(mean);
    p.components_ = std::move(components);
    p.var_ = std::move(var);
    p.ratio_ = std::move(ratio);
    p.sv_ = std::move(sv);
    p.n_samples_ = n_samples;
    p.finish();
    return p;
  }

  void fit(const SparseMatrix& x, index_t k) {
    const index_t n = x.rows, f = x.cols;
    MSSPLACE_CHECK(n >= 2, ValueError, "PCA: needs at least 2 descriptions to fit, got ", n);
    MSSPLACE_CHECK(k >= 1 && k <= std::min(n, f), ValueError, "PCA: n_components=", k,
                   " must be between 1 and min(n_samples, n_features)=min(", n, ", ", f, ")=", std::min(n, f),
                   " (scikit-learn's svd_solver='full' rule)");
    const index_t m = std::min(n, f);
    const double bytes = 8.0 * static_cast<double>(m) * static_cast<double>(m);
    MSSPLACE_CHECK(bytes <= opts_.max_dense_bytes, ValueError, "PCA: min(n_samples, n_features)=", m, " needs a ", m,
                   "x", m, " matrix (", bytes / (1 << 30), " GiB), above the ", opts_.max_dense_bytes / (1 << 30),
                   " GiB limit");
    n_samples_ = n;
    mean_ = Eigen::VectorXd::Zero(f);
    for (index_t p = 0; p < x.nnz(); ++p) mean_[x.indices[static_cast<std::size_t>(p)]] += x.values[static_cast<std::size_t>(p)];
    mean_ /= static_cast<double>(n);

    Eigen::MatrixXd sym = (f <= n) ? covariance(x) : gram(x);
    const double trace = sym.trace();
    Eigen::VectorXd lambda(k);
    Eigen::MatrixXd vecs(m, k);
    MSSPLACE_CHECK(detail::top_eigenpairs(sym, k, lambda, vecs), ValueError,
                   "PCA: eigen-decomposition did not converge");
    components_.resize(k, f);
    Eigen::MatrixXd u;  // [n, k] (unnormalised for the covariance route)
    if (f <= n) {
      components_ = vecs.transpose();
      finish();
      u = project(x);
    } else {
      u = vecs;
      // V = X_c^T U / S = (X^T U - mean (1^T U)) / S
      Eigen::MatrixXd xtu = Eigen::MatrixXd::Zero(f, k);
      for (index_t r = 0; r < n; ++r)
        for (auto p = x.indptr[static_cast<std::size_t>(r)]; p < x.indptr[static_cast<std::size_t>(r + 1)]; ++p)
          xtu.row(x.indices[static_cast<std::size_t>(p)]) += x.values[static_cast<std::size_t>(p)] * u.row(r);
      xtu -= mean_ * u.colwise().sum();
      for (index_t j = 0; j < k; ++j) {
        if (lambda[j] > 0) components_.row(j) = (xtu.col(j) / std::sqrt(lambda[j])).transpose();
        else components_.row(j).setZero();
      }
    }
    // svd_flip(u_based_decision=True)
    for (index_t j = 0; j < k; ++j) {
      index_t arg = 0;
      double best = -1;
      for (index_t i = 0; i < u.rows(); ++i)
        if (std::abs(u(i, j)) > best) best = std::abs(u(i, j)), arg = i;
      if (u(arg, j) < 0) components_.row(j) *= -1.0;
    }
    var_ = lambda / static_cast<double>(n - 1);
    sv_ = lambda.cwiseSqrt();
    const double total = trace / static_cast<double>(n - 1);
    ratio_ = total > 0 ? Eigen::VectorXd(var_ / total) : Eigen::VectorXd::Zero(k);
    finish();
  }

  /// (X - mean) components^T: [rows, K] in double.
  Matrix transform(const SparseMatrix& x) const {
    MSSPLACE_CHECK(fitted(), ValueError, "PCA::transform: not fitted");
    MSSPLACE_CHECK(x.cols == n_features(), ShapeError, "PCA::transform: input has ", x.cols,
                   " features, the model was fitted on ", n_features());
    return project(x);
  }

 private:
  // rows of X times components^T minus mean components^T.
  Matrix project(const SparseMatrix& x) const {
    const index_t k = components_.rows();
    Matrix y(x.rows, k);
    parallel_for(0, x.rows, [&](index_t r) {
      Eigen::RowVectorXd acc = -mean_proj_;
      for (auto p = x.indptr[static_cast<std::size_t>(r)]; p < x.indptr[static_cast<std::size_t>(r + 1)]; ++p)
        acc += x.values[static_cast<std::size_t>(p)] * comp_t_.row(x.indices[static_cast<std::size_t>(p)]);
      y.row(r) = acc;
    }, 64);
    return y;
  }
  void finish() {
    comp_t_ = components_.transpose();
    mean_proj_ = mean_.transpose() * comp_t_;
  }

  // X^T X - n mean mean^T, lower triangle filled (what the eigen-solver reads) then mirrored.
  Eigen::MatrixXd covariance(const SparseMatrix& x) const {
    const index_t f = x.cols;
    Eigen::MatrixXd c = Eigen::MatrixXd::Zero(f, f);
    // Each thread owns a range of columns a of C(:, a) (column-major: contiguous), sums over all rows.
    parallel_chunks(f, [&](int, std::int64_t lo, std::int64_t hi) {
      for (index_t r = 0; r < x.rows; ++r) {
        const auto b = x.indptr[static_cast<std::size_t>(r)], e = x.indptr[static_cast<std::size_t>(r + 1)];
        for (auto p = b; p < e; ++p) {
          const auto a = x.indices[static_cast<std::size_t>(p)];
          if (a < lo || a >= hi) continue;
          const double va = x.values[static_cast<std::size_t>(p)];
          double* col = c.col(a).data();
          for (auto q = p; q < e; ++q) col[x.indices[static_cast<std::size_t>(q)]] += va * x.values[static_cast<std::size_t>(q)];
        }
      }
    }, 16);
    c.noalias() -= static_cast<double>(x.rows) * mean_ * mean_.transpose();
    c.triangularView<Eigen::StrictlyUpper>() = c.transpose().triangularView<Eigen::StrictlyUpper>();
    return c;
  }

  // X_c X_c^T = X X^T - r 1^T - 1 r^T + (mean.mean) 1 1^T with r = X mean.
  Eigen::MatrixXd gram(const SparseMatrix& x) const {
    const index_t n = x.rows, f = x.cols;
    // CSC of X: for each feature, the rows containing it (increasing).
    std::vector<std::int64_t> cptr(static_cast<std::size_t>(f + 1), 0);
    for (auto c : x.indices) ++cptr[static_cast<std::size_t>(c) + 1];
    for (index_t c = 0; c < f; ++c) cptr[static_cast<std::size_t>(c + 1)] += cptr[static_cast<std::size_t>(c)];
    std::vector<std::int64_t> fill(cptr.begin(), cptr.end() - 1);
    std::vector<std::int32_t> rows(x.indices.size());
    std::vector<double> vals(x.indices.size());
    Eigen::VectorXd r = Eigen::VectorXd::Zero(n);
    for (index_t i = 0; i < n; ++i)
      for (auto p = x.indptr[static_cast<std::size_t>(i)]; p < x.indptr[static_cast<std::size_t>(i + 1)]; ++p) {
        const auto c = static_cast<std::size_t>(x.indices[static_cast<std::size_t>(p)]);
        const auto dst = static_cast<std::size_t>(fill[c]++);
        rows[dst] = static_cast<std::int32_t>(i);
        vals[dst] = x.values[static_cast<std::size_t>(p)];
        r[i] += vals[dst] * mean_[static_cast<index_t>(c)];
      }
    Eigen::MatrixXd g = Eigen::MatrixXd::Zero(n, n);
    parallel_chunks(n, [&](int, std::int64_t lo, std::int64_t hi) {
      for (index_t c = 0; c < f; ++c) {
        const auto b = cptr[static_cast<std::size_t>(c)], e = cptr[static_cast<std::size_t>(c + 1)];
        for (auto p = b; p < e; ++p) {
          const auto i = rows[static_cast<std::size_t>(p)];
          if (i < lo || i >= hi) continue;
          double* col = g.col(i).data();
          for (auto q = p; q < e; ++q) col[rows[static_cast<std::size_t>(q)]] += vals[static_cast<std::size_t>(p)] * vals[static_cast<std::size_t>(q)];
        }
      }
    }, 16);
    const double mm = mean_.squaredNorm();
    g.array() += mm;
    g.colwise() -= r;
    g.rowwise() -= r.transpose();
    g.triangularView<Eigen::StrictlyUpper>() = g.transpose().triangularView<Eigen::StrictlyUpper>();
    return g;
  }

  Options opts_;
  index_t n_samples_ = 0;
  Eigen::VectorXd mean_, var_, ratio_, sv_;
  Matrix components_;
  Matrix comp_t_;  // [n_features, K]
  Eigen::RowVectorXd mean_proj_;
};

}  // namespace mssplace::text

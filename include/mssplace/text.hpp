#pragma once
// Text branch inputs: Unicode rules of Python, TF-IDF and PCA equal to
// scikit-learn, the fitted TF-IDF+PCA model file, and dataset text inputs.
#include "mssplace/text/unicode.hpp"
#include "mssplace/text/tfidf.hpp"
#include "mssplace/text/pca.hpp"
#include "mssplace/text/tfidf_pca.hpp"
#include "mssplace/text/text_inputs.hpp"

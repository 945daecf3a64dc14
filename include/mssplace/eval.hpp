#pragma once
// Evaluation and retrieval: exact and approximate k-NN, the OpenPlaceRecognition
// AR@N / AR@1% protocol, result tables/JSON, the PointNetVLAD Oxford split.
#include "mssplace/eval/csv.hpp"
#include "mssplace/eval/hnsw.hpp"
#include "mssplace/eval/knn.hpp"
#include "mssplace/eval/pointnetvlad.hpp"
#include "mssplace/eval/recall.hpp"
#include "mssplace/eval/report.hpp"

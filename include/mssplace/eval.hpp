#pragma once
// Evaluation and retrieval: exact and approximate k-NN, the OpenPlaceRecognition
// AR@N / AR@1% protocol, result tables/JSON, the PointNetVLAD Oxford split.
// Not included here: mssplace/eval/hnsw.hpp (approximate search). Debian's hnswlib
// headers define non-inline globals (its SIMD distance pointers), so include
// hnsw.hpp from exactly one translation unit of a program.
#include "mssplace/eval/frame_protocol.hpp"
#include "mssplace/eval/knn.hpp"
#include "mssplace/eval/pointnetvlad.hpp"
#include "mssplace/eval/recall.hpp"
#include "mssplace/eval/report.hpp"

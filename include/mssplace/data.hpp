#pragma once
// Datasets: CSV, image and point-cloud file I/O, the Oxford / NCLT / KITTI
// loaders, camera setups, batches, the prefetching loader and the train-time
// augmentations (augment_*.hpp, reference §8.8).
#include "mssplace/data/augment_cloud.hpp"
#include "mssplace/data/augment_image.hpp"
#include "mssplace/data/augment_bev.hpp"
#include "mssplace/data/bev_raster.hpp"
#include "mssplace/data/cameras.hpp"
#include "mssplace/data/cloud_batch.hpp"
#include "mssplace/data/cloud_io.hpp"
#include "mssplace/data/image_io.hpp"
#include "mssplace/data/kitti.hpp"
#include "mssplace/data/kitti_bev.hpp"
#include "mssplace/data/kitti_bev_polar.hpp"
#include "mssplace/data/loader.hpp"
#include "mssplace/data/nclt.hpp"
#include "mssplace/data/oxford.hpp"
#include "mssplace/data/place_dataset.hpp"
#include "mssplace/data/sample.hpp"

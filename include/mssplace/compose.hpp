#pragma once
// Compile-time composition: Sequential, Residual, Parallel, Repeat, Named.

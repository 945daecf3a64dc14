#pragma once
// All dense layers (forward-only; built from ops).

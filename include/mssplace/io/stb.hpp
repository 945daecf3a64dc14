#pragma once
// stb_image / stb_image_write (Debian libstb-dev), compiled into each
// translation unit that includes this header with internal linkage
// (STB_*_STATIC), so mssplace stays header-only and never clashes with a
// user's own stb build. Every mssplace header that needs stb includes this
// one header (it is #pragma once, so the implementation appears once per TU).
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_NO_HDR
#define STBI_NO_LINEAR
#define STBI_NO_GIF
#define STBI_NO_PSD
#define STBI_NO_PIC
#define STBI_NO_PNM
#define STBI_NO_TGA
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image.h>
#include <stb/stb_image_write.h>
#undef STB_IMAGE_IMPLEMENTATION
#undef STB_IMAGE_WRITE_IMPLEMENTATION

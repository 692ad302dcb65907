# The pin wheel ships urdfdom without its headers package config; the extension
# does not parse URDF, so an empty package satisfies pinocchio's config.
set(urdfdom_headers_FOUND TRUE)
set(urdfdom_headers_VERSION 1.0.0)
if(NOT TARGET urdfdom_headers::urdfdom_headers)
  add_library(urdfdom_headers::urdfdom_headers INTERFACE IMPORTED)
endif()

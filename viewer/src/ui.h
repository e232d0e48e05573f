// The ImGui panels: functions of the App state.
#ifndef STRIDE_VIEWER_UI_H_
#define STRIDE_VIEWER_UI_H_

#include "app.h"

namespace stride::viewer {

// Width of the panel on the left and height of the status line, window coordinates; the 3D view
// fills the rest.
float PanelWidth(int window_width);
inline constexpr float kStatusHeight = 26.0f;

// Draws every panel for this frame; records widget rectangles into app.widgets.
void DrawPanels(App& app, int width, int height);

}  // namespace stride::viewer

#endif  // STRIDE_VIEWER_UI_H_

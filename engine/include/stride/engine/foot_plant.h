// Foot plants from a foot's own trajectory: when a toe is down and slow it is in contact; each
// contact becomes one plant (the toe's mean place there, on its floor), held where the leg can
// reach it. The swing foot is steered onto its plant in the air before it lands (the ramp in: the
// plant's place at the animation's own toe height, eased in over kFootRampIn frames), so that it
// lands where it stays instead of sliding there along the floor; after the contact the toe is
// held on its plant while the animation's toe is still behind it (up to kFootHoldOut frames),
// then let go over kFootRampOut frames toward the animation, its target the plant's place at the
// toe's own height, so that it lifts off forward. The walk's synthesizer plans its mannequin's
// plants with it, and retargeting plans a character's on the character's own legs.
#ifndef STRIDE_ENGINE_FOOT_PLANT_H_
#define STRIDE_ENGINE_FOOT_PLANT_H_

#include <Eigen/Core>
#include <vector>

namespace stride {

// One foot at one frame: hip, ankle and toe positions (world, metres; y up, floor at y = 0).
struct LegSample {
  Eigen::Vector3d hip, ankle, toe;
  // This sample's own time step and walking speed (a walk whose speed changes); 0: the
  // planner's arguments.
  double dt = 0.0, speed = 0.0;
};

// Frames over which a swing foot is steered onto its plant before it lands, and let go after.
inline constexpr int kFootRampIn = 9, kFootRampOut = 3;
// Frames over which a landing toe comes down onto its plant at the contact's start.
inline constexpr int kFootSlap = 2;
// Frames at most that a lifting toe is held over its plant while the animation's toe is behind it.
inline constexpr int kFootHoldOut = 3;
// Frames more that it is held while the other foot has not come down (no flight).
inline constexpr int kFootHoldSupport = 1;
// The most a let-go toe's target rises per second (m/s, times the body's scale): the clips' toes
// leave the floor at up to 1.56 m/s at 1.75 m/s (1.1-1.3 m/s at 1.3 m/s); an animation that lifted
// its toe while the toe was held (7.6 cm in one frame at 1.75 m/s: 2.3 m/s) is caught up with,
// not jumped to.
inline constexpr double kMaxLiftSpeed = 1.0;

// One foot's lock at one frame: whether the toe is in contact, and how strongly (0..1) it is held
// at `target` (its toe position; before the contact, the plant's place at the toe's own height).
struct FootLock {
  bool contact = false;
  double weight = 0.0;
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  // The foot is steered in the air (onto a plant before it lands, or stepped from one plant to
  // the next), not held on the floor: its target may move from frame to frame.
  bool steer = false;
  // Over the contact's first kFootSlap frames: the toe's height over `target` as it comes down
  // (the place to put it is target + lift up; `target` stays the plant).
  double lift = 0.0;
  Eigen::Vector3d Placed() const { return target + Eigen::Vector3d(0.0, lift, 0.0); }
};

// A toe is in contact while it is within 4 cm (times `length_scale`) of `toe_floor` and slower
// horizontally than max(0.3, 0.6 * speed) m/s (times `length_scale`); short gaps are filled and
// contacts shorter than 3 frames dropped. A contact is kept only where the target is within
// `leg_length` of the hip (ankle-to-toe offset allowed for). `dt`: seconds between samples;
// `length_scale`: the body's size over the mannequin's (1 for the mannequin); `ramp_in`: frames of
// the ramp in (fewer where a streamed walker sees less of what comes).
//
// `stands_at_start`, `stands_at_end`: the first (last) frame is the walker standing still (a
// walk's start, end). The toe there is a plant, held while it stays within 1.5 cm of it. At the
// end, a foot that reaches it along the floor (the blend into the standing pose draws a trailing
// foot forward, and its last plant, behind the standing body, is out of reach) is stepped there
// from its last plant instead, lifted over the floor (a steered target, `FootLock::steer`), and
// a foot that swings there is steered onto it as onto any plant. At the start, the first steps
// (made while the walk blends in from standing, low) are stepped from plant to plant while the
// toe stays within 8 cm of the floor between them.
//
// `other_contacts` (optional, one flag per frame: ToeContacts of the other foot): a walker always
// has a foot down, so a toe lifting off is also held on its plant (up to kFootHoldOut frames)
// until the other foot has come down, one frame of double support at least. `own_contacts`
// (optional): ToeContacts of this foot, when the caller has them (not made again).
std::vector<FootLock> PlanFootLocks(const std::vector<LegSample>& legs, double leg_length,
                                    double dt, double speed, double toe_floor,
                                    double length_scale = 1.0, int ramp_in = kFootRampIn,
                                    bool stands_at_start = false, bool stands_at_end = false,
                                    const std::vector<char>* other_contacts = nullptr,
                                    const std::vector<char>* own_contacts = nullptr);
// The same into `locks` (resized to legs.size()), reusing its storage.
void PlanFootLocks(const std::vector<LegSample>& legs, double leg_length, double dt, double speed,
                   double toe_floor, double length_scale, std::vector<FootLock>* locks,
                   int ramp_in = kFootRampIn, bool stands_at_start = false,
                   bool stands_at_end = false, const std::vector<char>* other_contacts = nullptr,
                   const std::vector<char>* own_contacts = nullptr);

// The contact flags PlanFootLocks starts from (the rule above, short gaps filled, contacts
// shorter than 3 frames dropped), one per frame into `contacts`.
void ToeContacts(const std::vector<LegSample>& legs, double dt, double speed, double toe_floor,
                 double length_scale, std::vector<char>* contacts);

}  // namespace stride

#endif  // STRIDE_ENGINE_FOOT_PLANT_H_

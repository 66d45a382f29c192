//! Training data: the depth teacher's ([`teacher`]: seeded scenes, depth frames, labelled
//! grasps, its training and check) and the students' paired images ([`pairs`]: captured
//! over Zenoh, filtered D -> D', labelled by the teacher, the students' training).

pub mod pairs;
pub mod teacher;
